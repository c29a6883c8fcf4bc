#!/usr/bin/python3
"""poce_bullet.write_dataset: a dataset of a task that is not ours (a made-up pendulum, two
costs, episodes of uneven length, three shards) that `shards verify` accepts, whose columns the
C++ reader decodes bit for bit as written (`shards digest` against the Python digest of what
was written, M and D included), that `train` learns from; and the refusals, each naming the field
and leaving nothing behind. Usage: writer_test.py SHARDS_BINARY TRAIN_BINARY"""
import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [os.path.join(HERE, "..", "python")]
from poce_bullet import ShardError, digest, read_dataset, write_dataset  # noqa: E402
from poce_bullet.writer import max_cost_state  # noqa: E402

SHARDS, TRAIN = sys.argv[1:3] if len(sys.argv) >= 3 else ("build/tools/shards", "build/trainer/train")


def pendulum(seed=0, lengths=(30, 45, 20, 60, 25, 40)):
    rng = np.random.default_rng(seed)
    n = sum(lengths)
    obs = rng.normal(size=(n, 3)).astype(np.float32)
    ends = np.cumsum(lengths) - 1
    timeouts = np.zeros(n, bool)
    timeouts[ends] = True
    terminals = np.zeros(n, bool)
    terminals[ends[1]], timeouts[ends[1]] = True, False  # one episode ends in a terminal state
    return {"observations": obs, "actions": rng.uniform(-2, 2, size=(n, 1)).astype(np.float32),
            "rewards": rng.normal(size=n).astype(np.float32), "costs": rng.uniform(0, 1, size=(n, 2)).astype(np.float32),
            "terminals": terminals, "timeouts": timeouts}


class WriteDataset(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = os.path.join(self.tmp.name, "pendulum")

    def tearDown(self):
        self.tmp.cleanup()

    def write(self, arrays, **kw):
        args = dict(task="FakePendulum", cost_limits=[0.8, 0.5], action_low=-2, action_high=2, phi=0.7, dataset_seed=3, shards=3,
                    block_size=50)
        args.update(kw)
        return write_dataset(self.dir, arrays, **args)

    def test_the_cpp_reader_reads_what_was_written_bit_for_bit(self):
        arrays = pendulum()
        manifest = self.write(arrays)
        self.assertEqual((manifest.transitions, manifest.episodes, manifest.shard_count), (220, 6, 3))
        verify = subprocess.run([SHARDS, "verify", self.dir], capture_output=True, text=True)
        self.assertEqual(verify.returncode, 0, verify.stderr)
        _, header, read = read_dataset(self.dir)
        self.assertEqual(list(header.cost_limits), [np.float32(0.8), np.float32(0.5)])
        for name, column in (("obs", "observations"), ("action", "actions"), ("reward", "rewards"), ("cost", "costs")):
            np.testing.assert_array_equal(read[name], arrays[column])
        starts = np.r_[True, (arrays["terminals"] | arrays["timeouts"])[:-1]]
        m, d, m_next = max_cost_state(arrays["costs"], starts)
        for name, values in (("max_cost", m), ("cost_increment", d), ("next_max_cost", m_next)):
            np.testing.assert_array_equal(read[name], values)
        self.assertTrue(np.all(read["max_cost"][starts] == 0))
        ours = digest(read)
        cpp = dict(line.split() for line in subprocess.run([SHARDS, "digest", self.dir], capture_output=True, text=True,
                                                           check=True).stdout.splitlines() if len(line.split()) == 2)
        for name, value in ours.items():
            self.assertEqual(int(cpp[name]), value, name)

    def test_train_learns_from_a_task_that_is_not_ours(self):
        self.write(pendulum())
        run = os.path.join(self.tmp.name, "run")
        done = subprocess.run([TRAIN, "--data", self.dir, "--algo", "bc", "--steps", "30", "--hidden", "16,16", "--batch", "32",
                               "--out", run, "--quiet"], capture_output=True, text=True)
        self.assertEqual(done.returncode, 0, done.stderr)
        with open(os.path.join(run, "run.json")) as f:
            summary = f.read()
        self.assertIn('"complete": true', summary)
        self.assertIn('"task": "FakePendulum"', summary)

    def test_refuses_what_the_readers_refuse_and_leaves_nothing(self):
        def broken(edit):
            arrays = pendulum()
            edit(arrays)
            return arrays
        cases = [
            (broken(lambda a: a["costs"].__setitem__((5, 0), 1.5)), {}, "field 'cost'"),
            (broken(lambda a: a["observations"].__setitem__((7, 1), np.nan)), {}, "field 'obs'"),
            (broken(lambda a: a["actions"].__setitem__((3, 0), 7.0)), {}, "field 'action'"),
            (broken(lambda a: a["timeouts"].__setitem__(-1, False)), {}, "does not end"),
            (broken(lambda a: a.pop("rewards")), {}, "rewards: missing"),
            (pendulum(), {"phi": 1.5}, "phi"),
            (pendulum(), {"cost_limits": [0.8]}, "costs: shape"),
            (pendulum(), {"obs_names": ["x", "y"]}, "obs_names"),
            (pendulum(), {"shards": 7}, "shards"),
        ]
        for arrays, kw, phrase in cases:
            with self.subTest(phrase=phrase):
                with self.assertRaises(ShardError) as caught:
                    self.write(arrays, **kw)
                self.assertIn(phrase, str(caught.exception))
                self.assertFalse(os.path.exists(self.dir) or os.path.exists(self.dir + ".tmp"))
        self.write(pendulum())
        with self.assertRaises(ShardError) as caught:
            self.write(pendulum())
        self.assertIn("already exists", str(caught.exception))


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1])

#!/usr/bin/python3
"""Cross-language checks of `shards export/import` with h5py and numpy, the way DSRL and
OmniSafe loaders read files: keys, shapes, dtypes and values; imports of hand-made files;
training on them; a clear error and no output for bad input.

    interop_test.py SHARDS_BINARY TRAIN_BINARY COLLECT_BINARY
"""
import hashlib
import os
import subprocess
import sys
import tempfile
import unittest
import zipfile

import h5py
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
from poce_bullet import shards as read_shard  # noqa: E402

SHARDS, TRAIN, COLLECT = sys.argv[1:4] if len(sys.argv) >= 4 else ("build/tools/shards", "build/trainer/train", "build/collector/collect")


def run(*args):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True)


def hand_made_dsrl(path, n_episodes=4, length=25, obs_dim=5, act_dim=2, seed=0, **spoil):
    """A file laid out as DSRL's (float32, terminals/timeouts as bool), binary costs."""
    rng = np.random.default_rng(seed)
    n = n_episodes * length
    observations = rng.normal(size=(n, obs_dim)).astype(np.float32)
    next_observations = np.roll(observations, -1, axis=0)  # next_obs[t] = obs[t + 1] within an episode
    next_observations[length - 1::length] = rng.normal(size=(n_episodes, obs_dim))
    data = {
        "observations": observations,
        "next_observations": next_observations,
        "actions": rng.uniform(-1, 1, size=(n, act_dim)).astype(np.float32),
        "rewards": rng.normal(size=n).astype(np.float32),
        "costs": (rng.uniform(size=n) < 0.2).astype(np.float32),
        "terminals": np.zeros(n, dtype=bool),
        "timeouts": np.zeros(n, dtype=bool),
    }
    data["timeouts"][length - 1::length] = True
    for key, value in spoil.items():
        if value is None:
            del data[key]
        else:
            data[key] = value(data[key])
    with h5py.File(path, "w") as f:
        for key, value in data.items():
            f.create_dataset(key, data=value, compression="gzip")
    return data


class Interop(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.dir = cls.tmp.name
        cls.ours = os.path.join(cls.dir, "pointgoal")
        out = run(COLLECT, "--task", "PointGoal", "--phi", "0.6", "--episodes", "3", "--shards", "1", "--seed", "5", "--out", cls.ours)
        assert out.returncode == 0, out.stderr
        cls.manifest, cls.header, cls.arrays = read_shard.read_dataset(cls.ours)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_dsrl_export_reads_as_a_dsrl_loader_expects(self):
        path = os.path.join(self.dir, "pg.hdf5")
        out = run(SHARDS, "export", self.ours, "--format", "dsrl", path)
        self.assertEqual(out.returncode, 0, out.stderr)
        a, n = self.arrays, len(self.arrays["reward"])
        with h5py.File(path, "r") as f:
            for key in ("observations", "next_observations", "actions", "rewards", "costs", "terminals", "timeouts"):
                self.assertIn(key, f)
                self.assertEqual(f[key].compression, "gzip", key)
            self.assertEqual(f["observations"].shape, (n, 44))  # the plain observation, no M
            self.assertEqual(f["observations"].dtype, np.float32)
            self.assertEqual(f["rewards"].shape, (n,))
            self.assertEqual(f["terminals"].dtype, np.bool_)
            np.testing.assert_array_equal(f["observations"][:], a["obs"])
            np.testing.assert_array_equal(f["next_observations"][:], a["next_obs"])
            np.testing.assert_array_equal(f["actions"][:], a["action"])
            np.testing.assert_array_equal(f["rewards"][:], a["reward"])
            np.testing.assert_array_equal(f["costs"][:], a["cost"][:, 0])
            np.testing.assert_array_equal(f["timeouts"][:], a["timeout"].astype(bool))
            np.testing.assert_array_equal(f["max_costs"][:], a["max_cost"])
            # What OSRL does with it: episodes end at terminals | timeouts.
            self.assertEqual(int(np.sum(f["terminals"][:] | f["timeouts"][:])), 3)
            self.assertIn('task: "PointGoal"', f.attrs["poce_header"])

    def test_omnisafe_export_reads_as_omnisafe_loads_it(self):
        path = os.path.join(self.dir, "pg.npz")
        out = run(SHARDS, "export", self.ours, "--format", "omnisafe", path)
        self.assertEqual(out.returncode, 0, out.stderr)
        a, n = self.arrays, len(self.arrays["reward"])
        data = np.load(path)
        for key in ("obs", "action", "reward", "cost", "next_obs", "done"):  # OmniSafe's required fields
            self.assertIn(key, data)
            self.assertEqual(data[key].dtype, np.float32, key)
        self.assertEqual(data["obs"].shape, (n, 44))
        self.assertEqual(data["reward"].shape, (n, 1))
        np.testing.assert_array_equal(data["obs"], a["obs"])
        np.testing.assert_array_equal(data["reward"][:, 0], a["reward"])
        np.testing.assert_array_equal(data["done"][:, 0], (a["terminal"] | a["timeout"]).astype(np.float32))
        self.assertIn('task: "PointGoal"', bytes(data["poce_header"]).decode())

    def test_a_hand_made_dsrl_file_imports_and_trains(self):
        path = os.path.join(self.dir, "hand.hdf5")
        data = hand_made_dsrl(path)
        out_dir = os.path.join(self.dir, "hand")
        out = run(SHARDS, "import", path, "--format", "dsrl", "--task", "OfflinePointButton", "--out", out_dir)
        self.assertEqual(out.returncode, 0, out.stderr)
        self.assertIn("binary costs", out.stdout)
        _, header, arrays = read_shard.read_dataset(out_dir)
        self.assertEqual(header.task, "OfflinePointButton")
        with open(path, "rb") as f:
            self.assertEqual(header.provenance["source_sha256"], hashlib.sha256(f.read()).hexdigest())
        self.assertIn("binary", header.provenance["cost_values"])
        np.testing.assert_array_equal(arrays["obs"], data["observations"])
        np.testing.assert_array_equal(arrays["step"], np.tile(np.arange(25), 4))
        # M: the running maximum of the costs within each episode, before the step.
        costs = data["costs"].reshape(4, 25)
        expected = np.concatenate([np.concatenate([[0.0], np.maximum.accumulate(c)[:-1]]) for c in costs])
        np.testing.assert_array_equal(arrays["max_cost"][:, 0], expected.astype(np.float32))
        run_dir = os.path.join(self.dir, "hand-run")
        out = run(TRAIN, "--data", out_dir, "--algo", "poce", "--steps", "4", "--hidden", "16", "--cvae-hidden", "16", "--batch", "8",
                  "--threads", "1", "--out", run_dir)
        self.assertEqual(out.returncode, 0, out.stderr)
        self.assertIn("offline metrics only", out.stderr)
        self.assertTrue(os.path.exists(os.path.join(run_dir, "metrics.jsonl")))

    def test_our_export_imports_back_and_trains_with_evaluation(self):
        path = os.path.join(self.dir, "back.npz")
        self.assertEqual(run(SHARDS, "export", self.ours, "--format", "omnisafe", path).returncode, 0)
        back = os.path.join(self.dir, "back")
        out = run(SHARDS, "import", path, "--format", "omnisafe", "--out", back)
        self.assertEqual(out.returncode, 0, out.stderr)
        _, header, arrays = read_shard.read_dataset(back)
        self.assertEqual(read_shard.digest(arrays), read_shard.digest(self.arrays))  # bit for bit, from Python too
        out = run(TRAIN, "--data", back, "--algo", "bc", "--steps", "3", "--hidden", "16", "--batch", "8", "--eval-episodes", "1",
                  "--eval-steps", "20", "--out", os.path.join(self.dir, "back-run"))
        self.assertEqual(out.returncode, 0, out.stderr)
        self.assertIn("1 episodes of 20 steps: reward", out.stdout)  # evaluated in the simulator

    def test_a_dsrl_file_of_our_data_imports_and_trains_with_the_model_check(self):
        # Our export cut down to the seven keys DSRL publishes (no header: a foreign task, no
        # simulator), imported, and trained with --check model: the model is learnt from the file alone.
        full = os.path.join(self.dir, "full.hdf5")
        self.assertEqual(run(SHARDS, "export", self.ours, "--format", "dsrl", full).returncode, 0)
        path = os.path.join(self.dir, "dsrl-keys.hdf5")
        with h5py.File(full, "r") as src, h5py.File(path, "w") as dst:
            for key in ["observations", "next_observations", "actions", "rewards", "costs", "terminals", "timeouts"]:
                dst[key] = src[key][()]
        out_dir = os.path.join(self.dir, "dsrl-keys")
        out = run(SHARDS, "import", path, "--format", "dsrl", "--task", "OfflinePointGoal", "--out", out_dir)
        self.assertEqual(out.returncode, 0, out.stderr)
        _, header, arrays = read_shard.read_dataset(out_dir)
        for column in ["obs", "next_obs", "action", "reward", "cost", "max_cost", "step"]:
            np.testing.assert_array_equal(arrays[column], self.arrays[column], err_msg=column)
        run_dir = os.path.join(self.dir, "dsrl-model-run")
        out = run(TRAIN, "--data", out_dir, "--algo", "poce", "--check", "model", "--steps", "20", "--hidden", "16", "--cvae-hidden", "16",
                  "--batch", "8", "--threads", "1", "--model-members", "2", "--model-epochs", "2", "--model-check-every", "5",
                  "--model-horizon", "5", "--model-starts", "8", "--log-every", "10", "--out", run_dir)
        self.assertEqual(out.returncode, 0, out.stderr)
        self.assertIn("offline metrics only", out.stderr)
        self.assertIn("--check model: kept in " + out_dir + ".models/model-", out.stderr)
        with open(os.path.join(run_dir, "metrics.jsonl")) as f:
            self.assertIn('"model_check_cumulative_0"', f.read())

    def test_bad_files_fail_naming_the_key_and_write_nothing(self):
        cases = [
            ("missing", {"rewards": None}, "missing key 'rewards'"),
            ("lengths", {"actions": lambda a: a[:-1]}, "'actions' has 99 rows but 'observations' has 100"),
            ("dtype", {"observations": lambda a: a.astype(np.int32)}, "'observations' holds integer data"),
            ("shape", {"rewards": lambda a: np.stack([a, a], axis=1)}, "'rewards' has 2 columns"),
            ("nan", {"next_observations": lambda a: np.where(np.arange(a.size).reshape(a.shape) == 17, np.nan, a).astype(np.float32)},
             "'next_observations' row 3 column 2 is NaN"),
            ("never ends", {"timeouts": lambda a: np.concatenate([a[:-1], [False]])}, "never ends"),
        ]
        for name, spoil, expected in cases:
            path = os.path.join(self.dir, name + ".hdf5")
            hand_made_dsrl(path, **spoil)
            out_dir = os.path.join(self.dir, "bad-" + name)
            out = run(SHARDS, "import", path, "--format", "dsrl", "--task", "X", "--out", out_dir)
            self.assertNotEqual(out.returncode, 0, name)
            self.assertIn(expected, out.stderr, name)
            self.assertIn(path, out.stderr, name)
            self.assertFalse(os.path.exists(out_dir), name)
        # An OmniSafe-layout npz without its done key.
        path = os.path.join(self.dir, "nodone.npz")
        np.savez(path, obs=np.zeros((4, 3), np.float32), action=np.zeros((4, 2), np.float32), reward=np.zeros((4, 1), np.float32),
                 cost=np.zeros((4, 1), np.float32), next_obs=np.zeros((4, 3), np.float32))
        out = run(SHARDS, "import", path, "--format", "omnisafe", "--task", "X", "--out", os.path.join(self.dir, "nodone"))
        self.assertNotEqual(out.returncode, 0)
        self.assertIn("missing key 'done'", out.stderr)

    def test_declared_sizes_beyond_the_stored_data_are_refused_before_allocating(self):
        # An npz whose obs.npy header claims (10^11, 44) over 10 rows of data (zip CRCs valid).
        path = os.path.join(self.dir, "crafted.npz")
        n = 10
        np.savez(path, obs=np.zeros((n, 44), np.float32), action=np.zeros((n, 2), np.float32), reward=np.zeros(n, np.float32),
                 cost=np.zeros(n, np.float32), next_obs=np.zeros((n, 44), np.float32), done=np.ones(n, np.float32))
        with zipfile.ZipFile(path) as z:
            members = {name: z.read(name) for name in z.namelist()}
        obs = members["obs.npy"]
        claimed = obs.replace(b"(10, 44)", b"(100000000000, 44)")
        header_end = claimed.index(b"\n") + 1  # keep the header's padded length: trim spaces before the newline
        extra = len(claimed) - len(obs)
        claimed = claimed[:header_end - 1 - extra] + claimed[header_end - 1:]
        self.assertEqual(len(claimed), len(obs))
        members["obs.npy"] = claimed
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
            for name, data in members.items():
                z.writestr(name, data)
        out_dir = os.path.join(self.dir, "crafted")
        out = run(SHARDS, "import", path, "--format", "omnisafe", "--task", "X", "--out", out_dir)
        self.assertNotEqual(out.returncode, 0)
        self.assertIn(path + ": key 'obs' declares shape (100000000000, 44) of <f4, 17600000000000 bytes, but the member holds 1760 bytes",
                      out.stderr)
        self.assertNotIn("bad_alloc", out.stderr)
        self.assertFalse(os.path.exists(out_dir))
        # HDF5 datasets whose extents no stored data backs (chunked and contiguous, never written).
        for layout in ("chunked", "contiguous"):
            path = os.path.join(self.dir, f"sparse-{layout}.hdf5")
            hand_made_dsrl(path)
            with h5py.File(path, "a") as f:
                del f["observations"]
                f.create_dataset("observations", shape=(10 ** 11, 5), dtype=np.float32,
                                 **({"chunks": (1024, 5), "compression": "gzip"} if layout == "chunked" else {}))
            out = run(SHARDS, "import", path, "--format", "dsrl", "--task", "X", "--out", os.path.join(self.dir, "sparse"))
            self.assertNotEqual(out.returncode, 0, layout)
            self.assertIn(path + ": key 'observations' has extent (100000000000, 5), 2000000000000 bytes, but stores 0 bytes", out.stderr)

    def test_other_hdf5_layouts_read_the_same_values(self):
        # float64, uncompressed, and gzip with column-splitting chunks: HDF5 converts or reads them itself.
        expected = None
        for name, options in [("f64", {"dtype": np.float64}), ("plain", {}), ("narrow", {"compression": "gzip", "chunks": (7, 2)})]:
            path = os.path.join(self.dir, f"layout-{name}.hdf5")
            data = hand_made_dsrl(path, seed=3)
            with h5py.File(path, "a") as f:
                obs = f["observations"][:]
                del f["observations"]
                f.create_dataset("observations", data=obs.astype(options.pop("dtype", np.float32)), **options)
            out_dir = os.path.join(self.dir, "layout-" + name)
            out = run(SHARDS, "import", path, "--format", "dsrl", "--task", "X", "--out", out_dir)
            self.assertEqual(out.returncode, 0, out.stderr)
            _, _, arrays = read_shard.read_dataset(out_dir)
            np.testing.assert_array_equal(arrays["obs"], data["observations"])

    def test_a_damaged_hdf5_chunk_is_an_error(self):
        path = os.path.join(self.dir, "damaged.hdf5")
        self.assertEqual(run(SHARDS, "export", self.ours, "--format", "dsrl", path).returncode, 0)
        with h5py.File(path, "r") as f:
            info = f["observations"].id.get_chunk_info(1)
        with open(path, "r+b") as f:
            f.seek(info.byte_offset + info.size // 2)
            byte = f.read(1)
            f.seek(info.byte_offset + info.size // 2)
            f.write(bytes([byte[0] ^ 0x5A]))
        out_dir = os.path.join(self.dir, "damaged")
        out = run(SHARDS, "import", path, "--format", "dsrl", "--out", out_dir)
        self.assertNotEqual(out.returncode, 0)
        self.assertIn("'observations'", out.stderr)
        self.assertIn("damaged", out.stderr)
        self.assertFalse(os.path.exists(out_dir))

    def test_a_hand_made_omnisafe_file_splits_episodes_at_done(self):
        path = os.path.join(self.dir, "hand.npz")
        n = 30
        done = np.zeros((n, 1), np.float32)
        done[[9, 19, 29]] = 1
        obs = np.arange(n * 3, dtype=np.float32).reshape(n, 3)
        np.savez(path, obs=obs, action=np.zeros((n, 2), np.float32),
                 reward=np.ones((n, 1), np.float32), cost=np.full((n, 1), 0.5, np.float32), next_obs=np.roll(obs, -1, axis=0), done=done)
        out_dir = os.path.join(self.dir, "hand-omni")
        out = run(SHARDS, "import", path, "--format", "omnisafe", "--task", "SafetyPointGoal1", "--episode-steps", "10", "--out", out_dir)
        self.assertEqual(out.returncode, 0, out.stderr)
        self.assertIn("3 episodes", out.stdout)
        self.assertIn("continuous costs", out.stdout)
        _, _, arrays = read_shard.read_dataset(out_dir)
        np.testing.assert_array_equal(arrays["timeout"].nonzero()[0], [9, 19, 29])
        np.testing.assert_array_equal(arrays["episode_id"], np.repeat([0, 1, 2], 10))


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1])

#!/usr/bin/python3
"""One writer per output, and `--resume` only where there is a run: `train --resume` on an empty
directory, a missing one, one without config.txt or with a config.txt that does not parse exits 1
naming it and trains nothing; a first checkpoint that hits a full disk (a small tmpfs where this
process may mount one, else a file-size limit) keeps config.txt, and the resume after space is
freed writes the bytes of a run never stopped; a second collect or train on an output another
process holds exits 1 naming the owner's pid and the lock file, while array tasks of one
collection write their shards side by side; a lock left by a killed process is taken over.
Usage: one_writer_test.py COLLECT_BINARY TRAIN_BINARY SHARDS_BINARY"""
import fcntl
import os
import resource
import signal
import socket
import subprocess
import sys
import tempfile
import time
import unittest

COLLECT, TRAIN, SHARDS = sys.argv[1:4] if len(sys.argv) >= 4 else ("build/collector/collect", "build/trainer/train", "build/tools/shards")
SMALL_RUN = ["--hidden", "32,32", "--eval-episodes", "1", "--eval-steps", "20", "--threads", "1", "--quiet"]


os.environ["SOURCE_DATE_EPOCH"] = "1700000000"  # shards made at different times compare byte for byte


def run(args, **kw):
    return subprocess.run(args, capture_output=True, text=True, timeout=600, **kw)


def collect(out, *extra, episodes=6):
    return [COLLECT, "--task", "PointGoal", "--phi", "0.6", "--episodes", str(episodes), "--seed", "5", "--out", out, "--quiet", *extra]


def files_under(root):
    """{relative path: bytes} of every file under root."""
    found = {}
    for here, _, names in os.walk(root):
        for name in names:
            path = os.path.join(here, name)
            with open(path, "rb") as f:
                found[os.path.relpath(path, root)] = f.read()
    return found


def start(args):
    return subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def finish(process):
    """assertEqual's arguments that a process start() began exited 0: its code, 0 and its standard error."""
    _, stderr = process.communicate(timeout=600)
    return process.returncode, 0, stderr


def wait_for(path, process, seconds=60):
    deadline = time.time() + seconds
    while not os.path.exists(path):
        if process.poll() is not None or time.time() > deadline:
            raise AssertionError(f"{path} never appeared (process exit {process.poll()})")
        time.sleep(0.01)


class HeldLock:
    """A lock file held by this process, as another collect or train would hold it."""

    def __init__(self, path):
        self.file = open(path, "w")
        fcntl.flock(self.file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        self.file.write(f"pid {os.getpid()} on {socket.gethostname()}\n")
        self.file.flush()

    def release(self):
        self.file.close()


class OneWriter(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.data = os.path.join(cls.tmp.name, "data")
        result = run(collect(cls.data))
        assert result.returncode == 0, result.stderr

    def setUp(self):
        self.dir = tempfile.mkdtemp(dir=self.tmp.name)

    def train(self, out, *extra, steps=20):
        return [TRAIN, "--data", self.data, "--out", out, "--steps", str(steps), *SMALL_RUN, *extra]

    def test_resume_without_a_run_trains_nothing(self):
        empty = os.path.join(self.dir, "empty")
        os.mkdir(empty)
        done = os.path.join(self.dir, "done")
        self.assertEqual(run(self.train(done)).returncode, 0)
        os.remove(os.path.join(done, "config.txt"))
        garbled = os.path.join(self.dir, "garbled")
        os.mkdir(garbled)
        with open(os.path.join(garbled, "config.txt"), "w") as f:
            f.write("no-such-setting=3\n")
        cases = [(empty, "has no config.txt"), (os.path.join(self.dir, "missing"), "does not exist"),
                 (done, "has no config.txt"), (garbled, "config.txt does not read as a run's settings")]
        for out, phrase in cases:
            with self.subTest(out=os.path.basename(out)):
                before = files_under(out) if os.path.isdir(out) else None
                result = run([TRAIN, "--out", out, "--resume"])
                self.assertEqual(result.returncode, 1, result.stderr)
                self.assertIn(out, result.stderr)
                self.assertIn(phrase, result.stderr)
                self.assertEqual(files_under(out) if os.path.isdir(out) else None, before)  # nothing trained, nothing written
        result = run([TRAIN, "--resume"])
        self.assertEqual(result.returncode, 1)
        self.assertIn("pass --out RUN", result.stderr)

    def test_a_run_that_fails_before_its_settings_are_written_leaves_nothing(self):
        out = os.path.join(self.dir, "run")
        result = run([TRAIN, "--data", os.path.join(self.dir, "no-data"), "--out", out, *SMALL_RUN])
        self.assertEqual(result.returncode, 1)
        self.assertIn("no-data", result.stderr)
        self.assertFalse(os.path.exists(out))

    def test_a_first_checkpoint_on_a_full_disk_keeps_its_settings_and_resumes_to_the_same_bytes(self):
        straight = os.path.join(self.dir, "straight")
        self.assertEqual(run(self.train(straight)).returncode, 0)
        disk = os.path.join(self.dir, "disk")
        os.mkdir(disk)
        mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", disk], capture_output=True).returncode == 0
        try:
            out = os.path.join(disk, "run")
            if mounted:
                failed = run(self.train(out))
            else:  # no tmpfs here: a write past 256 KiB fails as on a full disk (EFBIG, not ENOSPC)
                def limit():
                    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
                    resource.setrlimit(resource.RLIMIT_FSIZE, (256 << 10, 256 << 10))
                failed = run(self.train(out), preexec_fn=limit)
            print(f"full disk from {'a 256 KiB tmpfs' if mounted else 'RLIMIT_FSIZE'}: {failed.stderr.strip()}", file=sys.stderr)
            self.assertEqual(failed.returncode, 1)
            self.assertIn(os.path.join(out, "checkpoints"), failed.stderr)  # the checkpoint it could not write
            self.assertIn(f"continue with: train --out {out} --resume", failed.stderr)
            self.assertTrue(os.path.isfile(os.path.join(out, "config.txt")))
            self.assertFalse(os.path.exists(os.path.join(out, "checkpoints", "latest.ckpt")))
            self.assertFalse(os.path.exists(os.path.join(out, "train.lock")))
            if mounted:
                self.assertEqual(subprocess.run(["mount", "-o", "remount,size=64m", disk]).returncode, 0)
            resumed = run([TRAIN, "--out", out, "--resume", "--quiet"])
            self.assertEqual(resumed.returncode, 0, resumed.stderr)
            self.assertEqual(files_under(out), files_under(straight))
        finally:
            if mounted:
                subprocess.run(["umount", disk])

    def test_a_second_train_on_a_held_run_exits_naming_the_owner(self):
        out = os.path.join(self.dir, "run")
        os.mkdir(out)
        held = HeldLock(os.path.join(out, "train.lock"))
        result = run(self.train(out))
        held.release()
        self.assertEqual(result.returncode, 1)
        self.assertIn(f"pid {os.getpid()} on {socket.gethostname()}", result.stderr)
        self.assertIn(os.path.join(out, "train.lock"), result.stderr)
        self.assertEqual(os.listdir(out), ["train.lock"])  # nothing of the run written

        # Two trains started together: one trains, the other exits naming it; the run is whole.
        os.remove(os.path.join(out, "train.lock"))
        first = start(self.train(out, steps=200))
        wait_for(os.path.join(out, "config.txt"), first)
        second = run(self.train(out, "--resume", steps=200))
        self.assertEqual(*finish(first))
        self.assertEqual(second.returncode, 1, second.stderr)
        self.assertIn(f"pid {first.pid} on", second.stderr)
        straight = os.path.join(self.dir, "straight")
        self.assertEqual(run(self.train(straight, steps=200)).returncode, 0)
        self.assertEqual(files_under(out), files_under(straight))

    def test_a_lock_a_killed_process_left_is_taken_over(self):
        out = os.path.join(self.dir, "run")
        os.mkdir(out)
        with open(os.path.join(out, "train.lock"), "w") as f:
            f.write("pid 4194303 on elsewhere\n")
        result = run(self.train(out))
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("was left by pid 4194303 on elsewhere", result.stderr)
        self.assertFalse(os.path.exists(os.path.join(out, "train.lock")))
        data = os.path.join(self.dir, "data")
        os.mkdir(data)
        with open(os.path.join(data, "shard-00000-of-00004.shard.lock"), "w") as f:
            f.write("pid 4194303 on elsewhere\n")
        result = run(collect(data))
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("was left by pid 4194303 on elsewhere", result.stderr)
        self.assertEqual(files_under(data), files_under(self.data))

    def test_one_collect_per_shard_while_array_tasks_write_side_by_side(self):
        data = os.path.join(self.dir, "data")
        os.mkdir(data)
        lock = os.path.join(data, "shard-00000-of-00004.shard.lock")
        held = HeldLock(lock)
        whole = run(collect(data))
        task0 = run(collect(data, "--shard-index", "0"))
        task1 = run(collect(data, "--shard-index", "1"))
        held.release()
        for result in whole, task0:
            self.assertEqual(result.returncode, 1, result.stderr)
            self.assertIn(f"{data} (shard 0 of 4) is being written by another process (pid {os.getpid()} on", result.stderr)
            self.assertIn(lock, result.stderr)
        self.assertEqual(task1.returncode, 0, task1.stderr)  # another shard of the same collection
        tasks = [start(collect(data, "--shard-index", str(i))) for i in (0, 2, 3)]
        for task in tasks:
            self.assertEqual(*finish(task))
        self.assertEqual(run([SHARDS, "manifest", data]).returncode, 0)
        self.assertEqual(files_under(data), files_under(self.data))

        # Two whole collections started together: one writes, the other exits naming it.
        big = os.path.join(self.dir, "big")
        first = start(collect(big, episodes=400))
        wait_for(os.path.join(big, "shard-00000-of-00004.shard.lock"), first)
        second = run(collect(big, episodes=400))
        self.assertEqual(*finish(first))
        self.assertEqual(second.returncode, 1, second.stderr)
        self.assertIn(f"pid {first.pid} on", second.stderr)
        self.assertEqual(run([SHARDS, "verify", big]).returncode, 0)
        self.assertEqual(sorted(os.listdir(big)), ["MANIFEST.pbtxt"] + [f"shard-0000{i}-of-00004.shard" for i in range(4)])


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1])

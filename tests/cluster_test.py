#!/usr/bin/python3
"""Issue 37 on a live single-node Slurm cluster (scripts/local-slurm.sh, started for these tests
and stopped after them): a collection as an array job, a sweep as an array job, a training job
requeued mid-run, and --status / --resubmit after a failed run; each against the same work done
locally. Needs root and Debian's slurm-wlm and munge (scripts/install-deps.sh): without them it
says so and exits 77, which ctest reports as skipped; a cluster that does not start is a failure.

    cluster_test.py COLLECT TRAIN SHARDS
"""
import filecmp
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..")
SWEEP = os.path.join(ROOT, "tools", "sweep.py")
LOCAL_SLURM = os.path.join(ROOT, "scripts", "local-slurm.sh")
COLLECT, TRAIN, SHARDS = (os.path.abspath(p) for p in sys.argv[1:4]) if len(sys.argv) >= 4 else (None,) * 3
TINY = ["--algo", "bc", "--hidden", "32", "--batch", "32", "--eval-episodes", "2", "--threads", "1", "--log-every", "50"]


def run(*args, **kwargs):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, **kwargs)


def sweep(*args):
    return run(sys.executable, SWEEP, "--train", TRAIN, *args)


def wait(condition, what, timeout=240):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if condition():
            return
        time.sleep(0.5)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def queue_empty(name):
    listed = run("squeue", "-h", "-n", name)
    return listed.returncode == 0 and not listed.stdout.strip()


def same_run(test, a, b):
    for f in ("metrics.jsonl", "run.json", os.path.join("checkpoints", "latest.ckpt")):
        test.assertTrue(filecmp.cmp(os.path.join(a, f), os.path.join(b, f), shallow=False), f"{a} and {b} differ in {f}")


class ClusterTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="poce-cluster-test-")
        started = run("bash", LOCAL_SLURM, "start", os.path.join(cls.dir, "cluster"))
        if started.returncode != 0:
            raise RuntimeError("the local Slurm cluster did not start (scripts/local-slurm.sh):\n" + started.stderr)
        os.environ["SLURM_CONF"] = started.stdout.strip()
        cls.data = os.path.join(cls.dir, "data")
        made = run(COLLECT, "--phi", "0.6", "--episodes", "8", "--shards", "2", "--seed", "5", "--out", cls.data)
        assert made.returncode == 0, made.stderr

    @classmethod
    def tearDownClass(cls):
        run("bash", LOCAL_SLURM, "stop", os.path.join(cls.dir, "cluster"))
        shutil.rmtree(cls.dir, ignore_errors=True)

    def test_a_collection_as_an_array_job_is_the_local_collection(self):
        local, cluster = os.path.join(self.dir, "collect-local"), os.path.join(self.dir, "collect-cluster")
        flags = ["--task", "CarGoal", "--phi", "0.5", "--episodes", "8", "--shards", "4", "--seed", "3"]
        self.assertEqual(run(COLLECT, *flags, "--out", local).returncode, 0)
        submitted = run(COLLECT, *flags, "--out", cluster, "--slurm", "--cpus-per-task", "1")
        self.assertEqual(submitted.returncode, 0, submitted.stderr)
        self.assertIn("manifest", submitted.stdout)
        wait(lambda: os.path.exists(os.path.join(cluster, "MANIFEST.pbtxt")) and queue_empty(f"collect-{os.path.basename(cluster)}"),
             "the shards and the manifest job")
        digests = [run(SHARDS, "digest", d) for d in (local, cluster)]  # each decoded column's CRC32C (headers hold the time)
        self.assertEqual(digests[0].returncode, 0, digests[0].stderr)
        self.assertEqual(digests[0].stdout, digests[1].stdout)
        with open(os.path.join(cluster, "MANIFEST.pbtxt")) as f:
            self.assertEqual(f.read().count("shards {"), 4)  # the manifest job listed every shard
        self.assertEqual(run(SHARDS, "verify", cluster).returncode, 0)

    def test_a_sweep_as_an_array_job_makes_the_local_sweeps_runs(self):
        local, cluster = os.path.join(self.dir, "sweep-local"), os.path.join(self.dir, "sweep-cluster")
        grid = ["--grid", "seed=0,1", "--grid", "algo=bc,bc-safe", "--", "--data", self.data, "--steps", "300", *TINY[2:]]
        self.assertEqual(sweep("--out", local, "--jobs", "2", *grid).returncode, 0)
        report = os.path.join(self.dir, "sweep-report")
        submitted = sweep("--out", cluster, "--slurm", "--report", report, *grid[:4], "--", *grid[5:])
        self.assertEqual(submitted.returncode, 0, submitted.stderr)
        self.assertIn("submitted array job", submitted.stderr)
        wait(lambda: "4 done" in sweep("--out", cluster, "--status", *grid).stdout, "the 4 runs")
        wait(lambda: os.path.exists(os.path.join(report, "table.md")), "the report job after the sweep")
        with open(os.path.join(report, "table.md")) as f:
            self.assertIn("bc-safe", f.read().lower())
        for name in sorted(os.listdir(local)):
            if name not in ("logs", "slurm"):
                same_run(self, os.path.join(local, name), os.path.join(cluster, name))
        again = sweep("--out", cluster, "--slurm", *grid)  # nothing left to do: nothing submitted
        self.assertEqual(again.returncode, 0)
        self.assertIn("nothing to submit", again.stderr)

    def test_a_requeued_or_time_limited_training_job_resumes_to_the_uninterrupted_files(self):
        # Run 0 is requeued from outside (scontrol requeue, as preemption does); run 1 gets the
        # USR1 Slurm sends before a time limit (scancel --signal USR1 --batch sends the same) and
        # requeues itself. Both resume from their checkpoints.
        local, cluster = os.path.join(self.dir, "requeue-local"), os.path.join(self.dir, "requeue-cluster")
        grid = ["--grid", "seed=4,5", "--", "--data", self.data, "--steps", "60000", "--checkpoint-every", "2000",
                "--algo", "bc", "--hidden", "256", "--batch", "256", "--eval-episodes", "1", "--threads", "1", "--log-every", "500"]
        self.assertEqual(sweep("--out", local, "--jobs", "2", *grid).returncode, 0)
        submitted = sweep("--out", cluster, "--slurm", *grid)
        self.assertEqual(submitted.returncode, 0, submitted.stderr)
        job = submitted.stdout.strip()

        def under_way(name):
            try:
                with open(os.path.join(cluster, name, "metrics.jsonl")) as f:
                    return len(f.readlines()) >= 3
            except OSError:
                return False
        wait(lambda: under_way("seed-4") and under_way("seed-5"), "both runs to log a few steps")
        self.assertEqual(run("scontrol", "requeue", f"{job}_0").returncode, 0)
        self.assertEqual(run("scancel", "--signal", "USR1", "--batch", f"{job}_1").returncode, 0)
        wait(lambda: "2 done" in sweep("--out", cluster, "--status", *grid).stdout, "the requeued runs to finish", timeout=300)
        for task, name in ((0, "seed-4"), (1, "seed-5")):
            self.assertIn("Restarts=1", run("scontrol", "show", "job", f"{job}_{task}").stdout, name)
            with open(os.path.join(cluster, "logs", name + ".log")) as f:
                self.assertIn("train: interrupted", f.read())  # it did stop mid-run, and resumed
            same_run(self, os.path.join(local, name), os.path.join(cluster, name))
        with open(os.path.join(cluster, "slurm", f"{job}_1.out")) as f:
            self.assertIn("requeueing this task", f.read())

    def test_status_names_the_failed_run_and_resubmit_runs_only_it(self):
        cluster = os.path.join(self.dir, "status-cluster")
        later = os.path.join(self.dir, "data-later")  # missing at first: its run fails
        grid = ["--grid", f"data={self.data},{later}", "--", "--steps", "100", *TINY]
        submitted = sweep("--out", cluster, "--slurm", *grid)
        self.assertEqual(submitted.returncode, 0, submitted.stderr)
        wait(lambda: "1 done" in sweep("--out", cluster, "--status", *grid).stdout
             and "1 failed" in sweep("--out", cluster, "--status", *grid).stdout, "one run done and one failed")
        status = sweep("--out", cluster, "--status", *grid).stdout
        failed = [line for line in status.splitlines() if " failed " in line]
        self.assertEqual(len(failed), 1, status)
        self.assertIn("data-data-later", failed[0])
        self.assertIn("exit 1", failed[0])
        self.assertIn("data-later", failed[0].split("exit 1", 1)[1])  # the log's last line names the missing data
        self.assertEqual(run(COLLECT, "--phi", "0.6", "--episodes", "4", "--shards", "1", "--seed", "6", "--out", later).returncode, 0)
        again = sweep("--out", cluster, "--resubmit", *grid)
        self.assertEqual(again.returncode, 0, again.stderr)
        with open(os.path.join(cluster, "slurm", "jobs.jsonl")) as f:
            submissions = [json.loads(line) for line in f]
        self.assertEqual(len(submissions), 2)
        self.assertEqual(submissions[0]["runs"], [0, 1])
        self.assertEqual(submissions[1]["runs"], [1])  # only the failed run
        wait(lambda: "2 done" in sweep("--out", cluster, "--status", *grid).stdout, "the resubmitted run")


if __name__ == "__main__":
    if COLLECT is None:
        sys.exit("usage: cluster_test.py COLLECT TRAIN SHARDS")
    missing = [b for b in ("munged", "slurmctld", "slurmd", "sbatch") if shutil.which(b) is None]
    if os.geteuid() != 0 or missing:
        print("cluster tests SKIPPED: " + ("they start Slurm's daemons and need root" if os.geteuid() != 0 else
              f"{', '.join(missing)} missing: bash scripts/install-deps.sh test installs slurm-wlm and munge"))
        sys.exit(77)
    unittest.main(argv=sys.argv[:1])

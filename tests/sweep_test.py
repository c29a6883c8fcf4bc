#!/usr/bin/python3
"""tools/sweep.py with a stand-in for train: grid expansion and names, skipping finished runs,
resuming unfinished ones, the array-job index."""
import fcntl
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
import unittest

TOOLS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools")
sys.path.insert(0, TOOLS)
import sweep  # noqa: E402

# Records its arguments; completes the run unless the run's seed is listed in FAIL_SEEDS, in
# which case it leaves a checkpoint (as a killed run does) and fails.
FAKE_TRAIN = textwrap.dedent("""\
    #!/usr/bin/python3
    import json, os, sys
    args = dict(a[2:].split("=", 1) for a in sys.argv[1:] if a.startswith("--") and "=" in a)
    out = sys.argv[sys.argv.index("--out") + 1]
    with open(os.environ["CALLS"], "a") as f:
        f.write(json.dumps({"out": os.path.basename(out), "resume": "--resume" in sys.argv, "args": args}) + "\\n")
    os.makedirs(os.path.join(out, "checkpoints"), exist_ok=True)
    open(os.path.join(out, "checkpoints", "latest.ckpt"), "w").close()
    if args.get("seed") in os.environ.get("FAIL_SEEDS", "").split(","):
        sys.exit(1)
    if args.get("seed") in os.environ.get("INTERRUPTED_SEEDS", "").split(","):
        sys.exit(130)  # as a run that a Ctrl-C or a scheduler's SIGTERM stopped
    if os.environ.get("PROGRESS_LINE"):  # as train writes into its log
        print(os.environ["PROGRESS_LINE"], file=sys.stderr, flush=True)
    if os.environ.get("SLEEP"):
        import time
        try:
            open(os.environ["CALLS"] + ".sleeping", "w").close()  # the test interrupts only from here on
            time.sleep(float(os.environ["SLEEP"]))
        except KeyboardInterrupt:
            sys.exit(130)
    with open(os.path.join(out, "run.json"), "w") as f:
        json.dump({"complete": True, "steps": int(args.get("steps", 1000))}, f)
    """)


class SweepTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp()
        self.train = os.path.join(self.dir, "train")
        with open(self.train, "w") as f:
            f.write(FAKE_TRAIN)
        os.chmod(self.train, 0o755)
        self.calls = os.path.join(self.dir, "calls.jsonl")
        self.out = os.path.join(self.dir, "runs")

    def sweep(self, *args, env=None):
        environment = {**os.environ, "CALLS": self.calls, **(env or {})}
        for variable in sweep.ARRAY_INDEX_VARIABLES:
            if variable not in (env or {}):
                environment.pop(variable, None)
        return subprocess.run([sys.executable, os.path.join(TOOLS, "sweep.py"), "--out", self.out, "--train", self.train, *args],
                              capture_output=True, text=True, env=environment)

    def calls_made(self):
        if not os.path.exists(self.calls):
            return []
        with open(self.calls) as f:
            calls = [json.loads(line) for line in f]
        os.remove(self.calls)
        return calls

    def test_a_grid_file_expands_each_table_and_names_runs_by_what_varies(self):
        path = os.path.join(self.dir, "grid.toml")
        with open(path, "w") as f:
            f.write('[fixed]\nsteps = 300\n\n[[grid]]\ndata = ["data/repro-PointGoal-phi0.8", "data/repro-CarGoal-phi0.8"]\n'
                    'algo = ["poce", "bc"]\nseed = [0, 1]\n\n[[grid]]\ndata = "data/repro-AntVelocity-phi0.8"\nalgo = "poce"\n'
                    'statewise-limit = 0.2\nseed = [0, 1]\nreward-conservatism = [true, false]\n')
        fixed, grids = sweep.read_grid_file(path)
        runs = sweep.expand(fixed, grids)
        self.assertEqual(len(runs), 2 * 2 * 2 + 2 * 2)
        self.assertEqual(runs[0], {"steps": "300", "data": "data/repro-PointGoal-phi0.8", "algo": "poce", "seed": "0"})
        self.assertEqual(runs[-1]["reward-conservatism"], "false")
        self.assertEqual(runs[-1]["statewise-limit"], "0.2")
        names = sweep.run_names(runs)
        self.assertEqual(names[0], "algo-poce_data-repro-PointGoal-phi0.8_seed-0")  # steps is the same everywhere: not in the name
        self.assertEqual(names[-1], "algo-poce_data-repro-AntVelocity-phi0.8_reward-conservatism-false_seed-1_statewise-limit-0.2")
        self.assertEqual(len(set(names)), len(names))
        out = self.sweep("--grid-file", path, "--list")
        self.assertEqual(out.returncode, 0, out.stderr)
        self.assertIn("12 runs (array job: --array=0-11)", out.stdout)
        with open(path, "a") as f:  # a table's label names its rows in report; it is no train flag
            f.write('label = "POCE on the ant"\n')
        self.assertEqual(sweep.expand(*sweep.read_grid_file(path)), runs)
        with open(path, "a") as f:
            f.write('\n[[grid]]\nalgo = "bc"\nlabel = 3\n')
        with self.assertRaisesRegex(sweep.SweepError, "label must be a string"):
            sweep.read_grid_file(path)

    def test_finished_runs_are_skipped_and_unfinished_ones_resumed(self):
        grid = ["--grid", "algo=poce,bc", "--grid", "seed=0,1,2", "--jobs", "2", "--", "--steps", "50", "--data", "D"]
        out = self.sweep(*grid, env={"FAIL_SEEDS": "2"})
        self.assertEqual(out.returncode, 1)  # two runs failed
        self.assertIn("failed (exit 1", out.stderr)
        first = self.calls_made()
        self.assertEqual(len(first), 6)
        self.assertFalse(any(c["resume"] for c in first))
        self.assertTrue(all(c["args"]["steps"] == "50" and c["args"]["data"] == "D" for c in first))
        self.assertTrue(all(c["args"]["threads"] == str(max(1, (os.cpu_count() or 1) // 2)) for c in first))
        out = self.sweep(*grid)  # again: only the two unfinished runs, from their checkpoints
        self.assertEqual(out.returncode, 0, out.stderr)
        again = self.calls_made()
        self.assertEqual(sorted(c["out"] for c in again), ["algo-bc_seed-2", "algo-poce_seed-2"])
        self.assertTrue(all(c["resume"] for c in again))
        self.assertEqual(self.sweep(*grid).returncode, 0)
        self.assertEqual(self.calls_made(), [])  # everything complete: nothing runs
        grid[grid.index("50")] = "80"  # more steps asked: every run continues
        self.assertEqual(self.sweep(*grid).returncode, 0)
        self.assertEqual(len(self.calls_made()), 6)

    def test_ctrl_c_starts_no_new_run_and_says_how_to_resume(self):
        environment = {**os.environ, "CALLS": self.calls, "SLEEP": "60"}
        sweep_run = subprocess.Popen([sys.executable, os.path.join(TOOLS, "sweep.py"), "--out", self.out, "--train", self.train,
                                      "--grid", "seed=0,1,2"], stderr=subprocess.PIPE, text=True, env=environment,
                                     start_new_session=True)
        for _ in range(600):  # until the first run sleeps where an interrupt ends it (30 s at most under load)
            if os.path.exists(self.calls + ".sleeping"):
                break
            time.sleep(0.05)
        os.killpg(sweep_run.pid, signal.SIGINT)  # what Ctrl-C sends to the terminal's process group
        _, err = sweep_run.communicate(timeout=30)
        self.assertEqual(sweep_run.returncode, 130, err)
        self.assertIn("run the same command again to resume", err)
        self.assertNotIn("Traceback", err)
        self.assertEqual(len(self.calls_made()), 1)

    def test_a_run_ended_by_an_interrupt_starts_no_further_run(self):
        # The worker sees the run's exit 130 before the main thread sees any KeyboardInterrupt
        # (or none comes: a scheduler signalled the run alone); the queued runs must not start.
        out = self.sweep("--grid", "seed=0,1,2", env={"INTERRUPTED_SEEDS": "0"})
        self.assertEqual(out.returncode, 130, out.stderr)
        self.assertIn("run the same command again to resume", out.stderr)
        self.assertEqual([c["out"] for c in self.calls_made()], ["seed-0"])

    def test_an_array_job_makes_only_its_own_run(self):
        grid = ["--grid", "seed=0,1,2", "--", "--steps", "5"]
        for variable in sweep.ARRAY_INDEX_VARIABLES:
            self.assertEqual(self.sweep(*grid, env={variable: "1"}).returncode, 0)
            self.assertEqual([c["out"] for c in self.calls_made()], ["seed-1"])
            shutil.rmtree(self.out)
        out = self.sweep(*grid, env={"SLURM_ARRAY_TASK_ID": "3"})
        self.assertEqual(out.returncode, 2)
        self.assertIn("run index 3 is outside the sweep's 3 runs", out.stderr)
        self.assertEqual(self.sweep("--index", "2", *grid).returncode, 0)
        self.assertEqual([c["out"] for c in self.calls_made()], ["seed-2"])

    def test_status_names_each_runs_state_and_its_logs_last_line(self):
        self.assertEqual(self.sweep("--grid", "seed=0,1", env={"FAIL_SEEDS": "1"}).returncode, 1)
        out = self.sweep("--grid", "seed=0,1,2", "--status")  # seed 2 is new to the grid
        self.assertEqual(out.returncode, 0, out.stderr)
        lines = out.stdout.splitlines()
        self.assertEqual(lines[0], "3 runs: 1 done, 0 running, 0 pending, 1 failed, 1 never started")
        self.assertRegex(lines[1], r"^\s+0  done\s+seed-0$")
        self.assertRegex(lines[2], r"^\s+1  failed\s+seed-1  exit 1")
        self.assertRegex(lines[3], r"^\s+2  never started\s+seed-2$")
        with open(os.path.join(self.out, "logs", "seed-1.exit")) as f:
            self.assertEqual(f.read(), "1\n")
        self.calls_made()

    def test_two_sweeps_on_one_directory_never_run_one_run_twice(self):
        os.makedirs(os.path.join(self.out, "logs"))
        with open(os.path.join(self.out, "logs", "seed-1.lock"), "w") as held:  # as a sweep running seed 1 holds it
            fcntl.flock(held, fcntl.LOCK_EX)
            out = self.sweep("--grid", "seed=0,1")
            self.assertEqual(out.returncode, 0, out.stderr)
            self.assertIn("seed-1: skipped, another sweep is running it", out.stderr)
            self.assertEqual([c["out"] for c in self.calls_made()], ["seed-0"])
            self.assertIn("1 running", self.sweep("--grid", "seed=0,1", "--status").stdout)
        self.assertEqual(self.sweep("--grid", "seed=0,1").returncode, 0)  # released: now it runs
        self.assertEqual([c["out"] for c in self.calls_made()], ["seed-1"])

    def test_resubmit_needs_an_earlier_submission_and_sbatch_errors_are_clear(self):
        out = self.sweep("--grid", "seed=0,1", "--resubmit")
        self.assertEqual(out.returncode, 2)
        self.assertIn("no earlier --slurm submission", out.stderr)
        out = self.sweep("--grid", "seed=0,1", "--slurm", env={"PATH": self.dir})  # no sbatch, no squeue here
        self.assertEqual(out.returncode, 2)
        self.assertIn("squeue", out.stderr)
        self.assertEqual(self.calls_made(), [])

    def test_progress_lines_count_the_runs_and_estimate_the_time_left_from_their_rates(self):
        grid = ["--grid", "seed=0,1", "--jobs", "1", "--progress-every", "0.1", "--", "--steps", "100"]
        line = "train: step 50/100 (50%), 25.0 updates/s, 2 s left, losses actor 0.1"
        out = self.sweep(*grid, env={"SLEEP": "1.5", "PROGRESS_LINE": line})
        self.assertEqual(out.returncode, 0, out.stderr)
        # The running run has 2 s left by its own rate; the waiting one is estimated as long as it.
        self.assertRegex(out.stderr, r"sweep: 0/2 runs done, 1 running, 1 waiting, about \d+ s left")
        self.assertRegex(out.stderr, r"sweep: 1/2 runs done, 1 running, 0 waiting, about \d+ s left")
        self.assertIn("sweep: [1/2] seed-0 (new): ok", out.stderr)
        grid[grid.index("100")] = "200"
        quiet = self.sweep("--quiet", *grid, env={"SLEEP": "0.5", "PROGRESS_LINE": line})
        self.assertEqual(quiet.returncode, 0, quiet.stderr)
        self.assertNotIn("runs done", quiet.stderr)
        self.assertIn("sweep: [2/2] seed-1 (resumed): ok", quiet.stderr)
        self.assertEqual(self.sweep("--grid", "seed=0", "--progress-every", "0").returncode, 2)

    def test_bad_grids_are_errors(self):
        self.assertIn("expected FLAG=VALUE", self.sweep("--grid", "seed").stderr)
        path = os.path.join(self.dir, "bad.toml")
        with open(path, "w") as f:
            f.write("[grids]\nseed = [0]\n")
        out = self.sweep("--grid-file", path)
        self.assertEqual(out.returncode, 2)
        self.assertIn("unknown table(s) grids", out.stderr)


if __name__ == "__main__":
    unittest.main()

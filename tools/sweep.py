#!/usr/bin/python3
"""sweep: run a grid of `train` runs, each into its own named run directory.

    sweep --out DIR --grid algo=poce,bc --grid seed=0,1,2 [--jobs N] -- --data D --steps 3000
    sweep --out DIR --grid-file grid.toml [--jobs N] [--list]

A grid is every combination of its flags' values. A grid file (TOML) holds `[fixed]` flags for
every run and one or more `[[grid]]` tables, each crossed on its own (list values vary, scalar
values are fixed for that table); the runs are the union of the tables, in order. `--grid`
adds its flags to every table; flags after `--` are fixed for every run. Each run is OUT/NAME, NAME spelling the values that vary across
the whole sweep (a path by its last component). A run whose run.json says it is complete at
the requested --steps is skipped, one with a checkpoint is resumed, the others start afresh,
so re-running a sweep finishes what is missing. Under SLURM_ARRAY_TASK_ID or
JOB_COMPLETION_INDEX (or --index) only that run of the list is made: a sweep is one array job
of `sweep --list`'s count. Standard library only; --jobs N runs N at a time, each with
--threads cores/N unless the grid sets threads.

On a Slurm cluster (the same grid flags):

    sweep ... --slurm [--partition P --time 2:00:00 --cpus-per-task 2 --mem 4G --throttle 20]
    sweep ... --status      done / running / pending / failed / never started, per run
    sweep ... --resubmit    submit the failed and never-started runs again (the last --slurm settings)

--slurm writes OUT/slurm/submit-K.sbatch and submits one array job over the runs still to do
(task I makes run I); a task is signalled (USR1) --signal-seconds before its time limit, its run
checkpoints and the task requeues itself, and a requeued or preempted task resumes its run
from the checkpoint. Each run leaves OUT/logs/NAME.log and NAME.exit (its exit code).
"""
import argparse
import concurrent.futures
import fcntl
import hashlib
import itertools
import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
import tomllib

ARRAY_INDEX_VARIABLES = ("SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX")


class SweepError(Exception):
    pass


def flag_text(value):
    """A grid value as train reads it: true/false for switches, lists comma-separated."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return ",".join(flag_text(v) for v in value)
    return str(value)


def parse_cli_grid(items):
    """--grid flag=v1,v2 entries as one grid table."""
    grid = {}
    for item in items:
        key, sep, values = item.partition("=")
        if not sep or not key or not values:
            raise SweepError(f"--grid {item!r}: expected FLAG=VALUE[,VALUE...]")
        grid[key.lstrip("-")] = values.split(",")
    return grid


def read_grid_file(path):
    try:
        with open(path, "rb") as f:
            spec = tomllib.load(f)
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise SweepError(f"{path}: {e}")
    unknown = set(spec) - {"fixed", "grid"}
    if unknown:
        raise SweepError(f"{path}: unknown table(s) {', '.join(sorted(unknown))} (expected [fixed] and [[grid]])")
    grids = spec.get("grid", [])
    if isinstance(grids, dict):
        grids = [grids]
    for i, grid in enumerate(grids):
        if "label" in grid and not isinstance(grid["label"], str):
            raise SweepError(f"{path}: [[grid]] table {i + 1}: label must be a string (the name report gives its runs)")
    return spec.get("fixed", {}), grids


def expand(fixed, grids):
    """The runs of a sweep: a list of {flag: text} in order, each grid crossed on its own; a
    run two grids share (the same flags) is listed once."""
    runs = []
    for grid in grids or [{}]:
        varying = [(k, v if isinstance(v, list) and v else [v]) for k, v in grid.items() if k != "label"]  # label: report's row name
        for combination in itertools.product(*(values for _, values in varying)):
            flags = {k.lstrip("-"): flag_text(v) for k, v in fixed.items()}
            flags.update({k.lstrip("-"): flag_text(v) for (k, _), v in zip(varying, combination)})
            if flags not in runs:
                runs.append(flags)
    return runs


def value_name(value):
    """A value as it appears in a run name: a path by its last component, no odd characters."""
    if "/" in value:
        value = os.path.basename(value.rstrip("/"))
    return re.sub(r"[^A-Za-z0-9.+-]+", "-", value).strip("-") or "x"


def run_names(runs):
    """NAME per run: the flags whose values differ across the sweep, as flag-value pairs."""
    keys = sorted({k for r in runs for k in r if len({r2.get(k) for r2 in runs}) > 1})
    names = []
    for r in runs:
        name = "_".join(f"{k}-{value_name(r[k])}" for k in keys if k in r) or "run"
        names.append(name)
    if len(set(names)) != len(names):
        duplicates = sorted({n for n in names if names.count(n) > 1})
        raise SweepError(f"two runs of the grid would share the directory {duplicates[0]} (the same flags twice?)")
    return names


def status(run_dir, steps):
    """done, resume or new, from the run directory alone."""
    try:
        with open(os.path.join(run_dir, "run.json")) as f:
            summary = json.load(f)
        if summary.get("complete") and (steps is None or str(summary.get("steps")) == str(steps)):
            return "done"
    except (OSError, ValueError):
        pass
    return "resume" if os.path.exists(os.path.join(run_dir, "checkpoints", "latest.ckpt")) else "new"


def exit_record(out, name):
    """The exit code the run's last attempt left in OUT/logs/NAME.exit, or None."""
    try:
        with open(os.path.join(out, "logs", name + ".exit")) as f:
            return int(f.read().strip())
    except (OSError, ValueError):
        return None


def last_line(path):
    try:
        with open(path, errors="replace") as f:
            lines = [line.strip() for line in f if line.strip()]
        return lines[-1] if lines else ""
    except OSError:
        return ""


def locked(out, name):
    """Whether a sweep on this machine holds the run's lock (it is running it now)."""
    try:
        with open(os.path.join(out, "logs", name + ".lock"), "a") as f:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                return True
            fcntl.flock(f, fcntl.LOCK_UN)
    except OSError:
        pass
    return False


def write_atomically(path, text):
    """Writes `path` through a temporary name: a reader never sees half of it."""
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.replace(path + ".tmp", path)


def job_name(out):
    """The Slurm job name of a sweep: one per output directory."""
    return "sweep-" + hashlib.sha256(os.path.abspath(out).encode()).hexdigest()[:12]


def scheduled_tasks(out):
    """{run index: 'running' or 'pending'} for the sweep's array tasks Slurm still has queued."""
    try:
        listed = subprocess.run(["squeue", "-h", "-r", "-n", job_name(out), "-o", "%K %T"], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise SweepError(f"squeue (is this a Slurm cluster?): {e}")
    if listed.returncode != 0:
        message = listed.stderr.strip().splitlines()
        raise SweepError(f"squeue failed (is a Slurm cluster reachable?): {message[-1] if message else listed.returncode}")
    tasks = {}
    for line in listed.stdout.splitlines():
        task, _, state = line.strip().partition(" ")
        if task.isdigit():
            tasks[int(task)] = "running" if state in ("RUNNING", "COMPLETING", "CONFIGURING") else "pending"
    return tasks


def run_states(out, names, runs, scheduler):
    """(state, detail) per run: done, running, pending, failed or never started, from run.json,
    the run's lock, its exit record and log, and the scheduler's queue (with `scheduler`)."""
    queued = scheduled_tasks(out) if scheduler else {}
    states = []
    for i, (name, run) in enumerate(zip(names, runs)):
        log = os.path.join(out, "logs", name + ".log")
        code = exit_record(out, name)
        if status(os.path.join(out, name), run.get("steps")) == "done":
            states.append(("done", ""))
        elif i in queued:
            states.append((queued[i], ""))
        elif locked(out, name):
            states.append(("running", "in a sweep on this machine"))
        elif code is not None and code != 0:
            states.append(("failed", f"exit {code}{' (interrupted: resumes from its checkpoint)' if code == 130 else ''}: {last_line(log)}"))
        elif os.path.exists(log):
            states.append(("failed", f"ended without a complete run.json or an exit record (killed?): {last_line(log)}"))
        else:
            states.append(("never started", ""))
    return states


def print_status(names, states):
    counts = {k: sum(1 for s, _ in states if s == k) for k in ("done", "running", "pending", "failed", "never started")}
    print(f"{len(names)} runs: " + ", ".join(f"{n} {k}" for k, n in counts.items()))
    for i, (name, (state, detail)) in enumerate(zip(names, states)):
        print(f"{i:4d}  {state:13s}  {name}" + (f"  {detail}" if detail else ""))


SLURM_SETTINGS = ("partition", "time", "cpus_per_task", "mem", "throttle", "sbatch_option", "signal_seconds")


def submit(args, fixed_args, runs, names, states):
    """One sbatch array job over the failed and never-started runs: task I makes run I."""
    todo = [i for i, (state, _) in enumerate(states) if state in ("failed", "never started")]
    busy = sum(1 for state, _ in states if state in ("running", "pending"))
    if not todo:
        print(f"sweep: nothing to submit ({sum(1 for s, _ in states if s == 'done')} done, {busy} running or pending)", file=sys.stderr)
        return 0
    slurm_dir = os.path.abspath(os.path.join(args.out, "slurm"))
    os.makedirs(slurm_dir, exist_ok=True)
    os.makedirs(os.path.join(args.out, "logs"), exist_ok=True)
    saved_path = os.path.join(slurm_dir, "settings.json")
    settings = {}
    if os.path.exists(saved_path):
        with open(saved_path) as f:
            settings = json.load(f)
    for key in SLURM_SETTINGS:
        if getattr(args, key) is not None:
            settings[key] = getattr(args, key)
    threads = {r.get("threads") for r in runs}
    settings.setdefault("cpus_per_task", int(threads.pop()) if len(threads) == 1 and None not in threads else 1)
    settings.setdefault("signal_seconds", 120)
    for key, low in (("cpus_per_task", 1), ("throttle", 1), ("signal_seconds", 1)):
        if settings.get(key) is not None and settings[key] < low:
            raise SweepError(f"--{key.replace('_', '-')} {settings[key]} must be at least {low}")
    task_args = ["--out", os.path.abspath(args.out), "--train", os.path.abspath(args.train) if os.path.exists(args.train) else args.train]
    if args.grid_file:
        task_args += ["--grid-file", os.path.abspath(args.grid_file)]
    for item in args.grid:
        task_args += ["--grid", item]
    array = ",".join(str(i) for i in todo) + (f"%{settings['throttle']}" if settings.get("throttle") else "")
    lines = ["#!/bin/bash", f"#SBATCH --job-name={job_name(args.out)}", f"#SBATCH --array={array}",
             f"#SBATCH --output={slurm_dir}/%A_%a.out", "#SBATCH --open-mode=append", f"#SBATCH --chdir={os.getcwd()}", "#SBATCH --requeue",
             f"#SBATCH --signal=B:USR1@{settings['signal_seconds']}", f"#SBATCH --cpus-per-task={settings['cpus_per_task']}"]
    for key in ("partition", "time", "mem"):
        if settings.get(key):
            lines.append(f"#SBATCH --{key}={settings[key]}")
    lines += [f"#SBATCH {option}" for option in settings.get("sbatch_option") or []]
    lines += ["# Array task I makes run I of the sweep (sweep --list); its log is OUT/logs/NAME.log.",
              "exec " + shlex.join([sys.executable, os.path.abspath(__file__), *task_args]) + ' --index "$SLURM_ARRAY_TASK_ID"' +
              (" -- " + shlex.join(fixed_args) if fixed_args else "")]
    number = 1 + sum(1 for f in os.listdir(slurm_dir) if f.startswith("submit-") and f.endswith(".sbatch"))
    script = os.path.join(slurm_dir, f"submit-{number}.sbatch")
    write_atomically(script, "\n".join(lines) + "\n")
    try:
        result = subprocess.run(["sbatch", "--parsable", script], capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise SweepError(f"sbatch: {e}")
    if result.returncode != 0:
        raise SweepError(f"sbatch {script} failed: {result.stderr.strip()}")
    job = result.stdout.strip().split(";")[0]
    write_atomically(saved_path, json.dumps(settings, indent=1))
    with open(os.path.join(slurm_dir, "jobs.jsonl"), "a") as f:
        f.write(json.dumps({"job": job, "script": script, "runs": todo}) + "\n")
    print(f"sweep: submitted array job {job}: {len(todo)} runs ({busy} already running or pending), script {script}", file=sys.stderr)
    print(job)
    if args.report:
        report = os.path.join(os.path.dirname(os.path.abspath(__file__)), "report" + (".py" if __file__.endswith(".py") else ""))
        runs_dirs = [os.path.join(os.path.abspath(args.out), n) for n in names]
        words = [sys.executable, report, "--out", os.path.abspath(args.report), *(["--labels", os.path.abspath(args.grid_file)] if args.grid_file else [])]
        lines = ["#!/bin/bash", f"#SBATCH --job-name={job_name(args.out)}-report", f"#SBATCH --output={slurm_dir}/report-%j.out",
                 f"#SBATCH --chdir={os.getcwd()}", *(f"#SBATCH --{k}={settings[k]}" for k in ("partition",) if settings.get(k)),
                 "# After the sweep's array job, whatever its runs' ends: the tables of the runs that logged metrics.",
                 "runs=()", f"for run in {shlex.join(runs_dirs)}; do [ -s \"$run/metrics.jsonl\" ] && runs+=(\"$run\"); done",
                 "exec " + shlex.join(words) + ' "${runs[@]}"']
        script = os.path.join(slurm_dir, f"report-{number}.sbatch")
        write_atomically(script, "\n".join(lines) + "\n")
        result = subprocess.run(["sbatch", "--parsable", f"--dependency=afterany:{job}", script], capture_output=True, text=True, timeout=120)
        if result.returncode != 0:
            raise SweepError(f"sbatch {script} failed: {result.stderr.strip()}")
        print(f"sweep: submitted the report job {result.stdout.strip().split(';')[0]} after it: {args.report}", file=sys.stderr)
    return 0


TRAIN_PROGRESS = re.compile(r"train: step (\d+)/(\d+) \(\d+%\), ([0-9.]+) updates/s")


def train_progress(log):
    """(step, steps, rate) from the last progress line a run wrote into its log, or None."""
    try:
        with open(log, "rb") as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(0, f.tell() - 65536))
            tail = f.read().decode("utf-8", "replace")
    except OSError:
        return None
    found = TRAIN_PROGRESS.findall(tail.replace("\r", "\n"))
    return tuple(float(x) for x in found[-1]) if found else None


def format_duration(seconds):
    """42 s, 3 min 05 s, 2 h 07 min (as train prints it)."""
    s = round(seconds)
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s // 60 % 60:02d} min"


class SweepProgress:
    """Runs done / running / left and the time left, on standard error: one line redrawn in place
    on a terminal, else a plain line every `every` seconds (the first within 3 s); the time left
    from the running runs' own progress lines (their step and rate) and the finished runs' times."""

    def __init__(self, total, jobs, every, quiet):
        self.total, self.jobs, self.every, self.quiet = total, jobs, every, quiet
        self.tty = sys.stderr.isatty()
        self.lock = threading.Lock()
        self.running = {}  # log path -> start time
        self.finished, self.durations = 0, []
        self.open = False
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.loop, daemon=True)

    def started(self, log):
        with self.lock:
            self.running[log] = time.monotonic()

    def ended(self, log):
        with self.lock:
            start = self.running.pop(log, None)
            self.finished += 1
            if start is not None:
                self.durations.append(time.monotonic() - start)

    def note(self, text):
        """A line that stays (a run's verdict)."""
        with self.lock:
            if self.open:
                sys.stderr.write("\n")
                self.open = False
            print(text, file=sys.stderr, flush=True)

    def line(self):
        now = time.monotonic()
        with self.lock:
            running = dict(self.running)
            finished, durations = self.finished, list(self.durations)
        left = self.total - finished - len(running)
        work, whole = 0.0, []  # seconds of work still to do; the whole length of each run we can estimate
        for log, start in running.items():
            seen = train_progress(log)
            if seen and seen[2] > 0:
                step, steps, rate = seen
                work += (steps - step) / rate
                whole.append((now - start) + (steps - step) / rate)
        whole += durations
        text = f"sweep: {finished}/{self.total} runs done, {len(running)} running, {left} waiting"
        if whole:
            work += left * sum(whole) / len(whole)
            text += f", about {format_duration(work / max(1, min(self.jobs, len(running) + left)))} left"
        return text

    def show(self):
        text = self.line()
        with self.lock:
            if self.tty:
                width = shutil.get_terminal_size((120, 24)).columns
                sys.stderr.write("\r" + text[: width - 1] + "\033[K")
                self.open = True
            else:
                sys.stderr.write(text + "\n")
            sys.stderr.flush()

    def loop(self):
        wait = 1.0 if self.tty else min(3.0, self.every)
        while not self.stop.wait(wait):
            self.show()
            wait = 1.0 if self.tty else self.every

    def __enter__(self):
        if not self.quiet:
            self.thread.start()
        return self

    def __exit__(self, *_):
        self.stop.set()
        if self.thread.is_alive():
            self.thread.join()
        if self.open:
            sys.stderr.write("\n")


def command(train, flags, run_dir, state, threads):
    args = [train]
    for key, value in flags.items():
        args.append(f"--{key}={value}")
    if "threads" not in flags:
        args.append(f"--threads={threads}")
    args += ["--out", run_dir]
    if state == "resume":
        args.append("--resume")
    return args


def array_index(explicit):
    if explicit is not None:
        return explicit
    for variable in ARRAY_INDEX_VARIABLES:
        if variable in os.environ:
            text = os.environ[variable]
            if not text.isdigit():
                raise SweepError(f"{variable}={text!r} is not a run index")
            return int(text)
    return None


def default_train():
    here = os.path.dirname(os.path.abspath(__file__))
    for candidate in (os.path.join(here, "..", "trainer", "train"), os.path.join(here, "..", "build", "trainer", "train")):
        if os.access(candidate, os.X_OK):
            return os.path.normpath(candidate)
    return "train"


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    fixed_args = []
    if "--" in argv:
        at = argv.index("--")
        argv, fixed_args = argv[:at], argv[at + 1:]
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0], epilog="Flags after -- go to every train run.")
    parser.add_argument("--out", required=True, help="directory of the run directories")
    parser.add_argument("--grid", action="append", default=[], metavar="FLAG=V1,V2", help="a train flag and its values (repeatable)")
    parser.add_argument("--grid-file", help="TOML file: [fixed] flags and [[grid]] tables")
    parser.add_argument("--jobs", type=int, default=1, help="runs at a time (default 1)")
    parser.add_argument("--index", type=int, help="make run I only (else SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX)")
    parser.add_argument("--list", action="store_true", help="print the runs, their status and commands; run nothing")
    parser.add_argument("--train", default=default_train(), help="the train binary (default: the build's)")
    parser.add_argument("--progress-every", type=float, default=30, metavar="SECONDS",
                        help="where standard error is not a terminal: a progress line every SECONDS (default 30; on a terminal one line is redrawn)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines (each run's verdict still prints)")
    cluster = parser.add_argument_group("Slurm")
    cluster.add_argument("--slurm", action="store_true", help="submit the runs still to do as one Slurm array job")
    cluster.add_argument("--status", action="store_true", help="each run: done, running, pending, failed (with its log's last line) or never started")
    cluster.add_argument("--resubmit", action="store_true", help="submit the failed and never-started runs again, with the last --slurm settings")
    cluster.add_argument("--partition", help="sbatch --partition")
    cluster.add_argument("--time", help="sbatch --time per run, e.g. 2:00:00")
    cluster.add_argument("--cpus-per-task", type=int, help="sbatch --cpus-per-task (default: the grid's threads, else 1); each run's --threads")
    cluster.add_argument("--mem", help="sbatch --mem per run, e.g. 4G")
    cluster.add_argument("--throttle", type=int, help="at most N runs at a time (the array's %%N)")
    cluster.add_argument("--sbatch-option", action="append", help="one more sbatch option, e.g. --sbatch-option=--qos=long (repeatable)")
    cluster.add_argument("--report", metavar="DIR", help="with --slurm: a job after the array (whatever its runs' ends) writes report's tables of the sweep's runs into DIR")
    cluster.add_argument("--signal-seconds", type=int, help="signal a run this long before its time limit, to checkpoint and requeue (default 120)")
    args = parser.parse_args(argv)
    try:
        if args.jobs < 1:
            raise SweepError(f"--jobs {args.jobs} must be at least 1")
        if not args.progress_every > 0:
            raise SweepError(f"--progress-every {args.progress_every} must be a positive number of seconds")
        fixed, grids = read_grid_file(args.grid_file) if args.grid_file else ({}, [])
        if args.grid:
            grids = grids + [parse_cli_grid(args.grid)] if not grids else [{**g, **parse_cli_grid(args.grid)} for g in grids]
        if fixed_args:
            fixed = dict(fixed)
            i = 0
            while i < len(fixed_args):  # --flag value, --flag=value or a bare switch
                key = fixed_args[i]
                if not key.startswith("--"):
                    raise SweepError(f"after --: {key!r} is not a flag")
                key, sep, value = key[2:].partition("=")
                if not sep:
                    if i + 1 < len(fixed_args) and not fixed_args[i + 1].startswith("--"):
                        value, i = fixed_args[i + 1], i + 1
                    else:
                        value = "true"
                fixed[key] = value
                i += 1
        runs = expand(fixed, grids)
        names = run_names(runs)
        index = array_index(args.index)
        if index is not None and not 0 <= index < len(runs):
            raise SweepError(f"run index {index} is outside the sweep's {len(runs)} runs (0 to {len(runs) - 1})")
    except SweepError as e:
        print(f"sweep: error: {e}", file=sys.stderr)
        return 2
    if args.status or args.slurm or args.resubmit:
        try:
            if args.resubmit and not os.path.exists(os.path.join(args.out, "slurm", "settings.json")):
                raise SweepError(f"--resubmit: {args.out} has no earlier --slurm submission")
            scheduler = os.path.exists(os.path.join(args.out, "slurm", "jobs.jsonl")) or not args.status
            states = run_states(args.out, names, runs, scheduler)
            if args.status:
                print_status(names, states)
                return 0
            return submit(args, fixed_args, runs, names, states)
        except SweepError as e:
            print(f"sweep: error: {e}", file=sys.stderr)
            return 2
    cpus = os.environ.get("SLURM_CPUS_PER_TASK", "")  # a scheduler's allocation, not the node's CPUs
    threads = max(1, (int(cpus) if cpus.isdigit() else os.cpu_count() or 1) // args.jobs)
    chosen = [index] if index is not None else range(len(runs))
    plan = []
    for i in chosen:
        run_dir = os.path.join(args.out, names[i])
        state = status(run_dir, runs[i].get("steps"))
        plan.append((i, names[i], state, command(args.train, runs[i], run_dir, state, threads)))
    if args.list:
        print(f"{len(runs)} runs (array job: --array=0-{len(runs) - 1})")
        for i, name, state, cmd in plan:
            print(f"{i:4d}  {state:6s}  {name}  {' '.join(cmd)}")
        return 0
    os.makedirs(os.path.join(args.out, "logs"), exist_ok=True)
    todo = [p for p in plan if p[2] != "done"]
    print(f"sweep: {len(runs)} runs, {len(plan) - len(todo)} complete, {len(todo)} to run ({args.jobs} at a time)", file=sys.stderr)

    # Set once a run ends interrupted (Ctrl-C reaches the runs first): no run starts after it, even
    # one a worker takes up before the main thread sees the KeyboardInterrupt.
    interrupted = threading.Event()
    children, children_lock = set(), threading.Lock()
    requeue = threading.Event()

    def forward(signum, _frame):
        """SIGTERM (a scheduler's kill, requeue or preemption) or USR1 (its time limit is near): the
        runs checkpoint and stop; after USR1 the array task requeues itself."""
        interrupted.set()
        if signum == signal.SIGUSR1:
            requeue.set()
        with children_lock:
            for child in children:
                try:
                    child.send_signal(signal.SIGTERM)
                except OSError:
                    pass

    signal.signal(signal.SIGTERM, forward)
    signal.signal(signal.SIGUSR1, forward)

    def execute(item):
        i, name, state, cmd = item
        log = os.path.join(args.out, "logs", name + ".log")
        if interrupted.is_set():
            return i, name, state, None, log
        with open(os.path.join(args.out, "logs", name + ".lock"), "a") as lock:
            try:  # two sweeps on one directory never run one run twice
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                return i, name, "busy", None, log
            exit_file = os.path.join(args.out, "logs", name + ".exit")
            if os.path.exists(exit_file):
                os.remove(exit_file)
            with open(log, "a") as f:
                with children_lock:
                    child = subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT)
                    children.add(child)
                progress.started(log)
                code = child.wait()
                progress.ended(log)
                with children_lock:
                    children.discard(child)
            write_atomically(exit_file, f"{code}\n")
        if code in (130, -signal.SIGINT, -signal.SIGTERM):
            interrupted.set()
        return i, name, state, code, log

    failed = 0
    pool = concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs)
    with SweepProgress(len(todo), args.jobs, args.progress_every, args.quiet) as progress:
        try:
            for n, (i, name, state, code, log) in enumerate(pool.map(execute, todo), 1):
                if code is None:
                    if state == "busy":
                        progress.note(f"sweep: {name}: skipped, another sweep is running it")
                    continue  # not started: an earlier run was interrupted, or another sweep has it
                verdict = "ok" if code == 0 else f"failed (exit {code}, see {log})"
                failed += code != 0
                progress.note(f"sweep: [{n}/{len(todo)}] {name} ({'resumed' if state == 'resume' else 'new'}): {verdict}")
        except KeyboardInterrupt:
            interrupted.set()  # Ctrl-C reaches the runs too (one process group): they checkpoint; start no new one
        pool.shutdown(wait=True, cancel_futures=True)  # nothing is queued unless interrupted
    if interrupted.is_set():
        if requeue.is_set() and os.environ.get("SLURM_JOB_ID"):
            print("sweep: the time limit is near: the run saved its checkpoint; requeueing this task to resume it", file=sys.stderr)
            subprocess.call(["scontrol", "requeue", os.environ["SLURM_JOB_ID"]])
            return 130
        print("sweep: interrupted: the runs under way saved their checkpoints (see their logs); "
              "run the same command again to resume them", file=sys.stderr)
        return 130
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

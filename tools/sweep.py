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
"""
import argparse
import concurrent.futures
import itertools
import json
import os
import re
import signal
import subprocess
import sys
import threading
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
    args = parser.parse_args(argv)
    try:
        if args.jobs < 1:
            raise SweepError(f"--jobs {args.jobs} must be at least 1")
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
    threads = max(1, (os.cpu_count() or 1) // args.jobs)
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

    def execute(item):
        i, name, state, cmd = item
        log = os.path.join(args.out, "logs", name + ".log")
        if interrupted.is_set():
            return i, name, state, None, log
        with open(log, "a") as f:
            code = subprocess.call(cmd, stdout=f, stderr=subprocess.STDOUT)
        if code in (130, -signal.SIGINT, -signal.SIGTERM):
            interrupted.set()
        return i, name, state, code, log

    failed = 0
    pool = concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs)
    try:
        for n, (i, name, state, code, log) in enumerate(pool.map(execute, todo), 1):
            if code is None:
                continue  # not started: an earlier run was interrupted
            verdict = "ok" if code == 0 else f"failed (exit {code}, see {log})"
            failed += code != 0
            print(f"sweep: [{n}/{len(todo)}] {name} ({'resumed' if state == 'resume' else 'new'}): {verdict}", file=sys.stderr)
    except KeyboardInterrupt:
        interrupted.set()  # Ctrl-C reaches the runs too (one process group): they checkpoint; start no new one
    pool.shutdown(wait=True, cancel_futures=True)  # nothing is queued unless interrupted
    if interrupted.is_set():
        print("sweep: interrupted: the runs under way saved their checkpoints (see their logs); "
              "run the same command again to resume them", file=sys.stderr)
        return 130
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

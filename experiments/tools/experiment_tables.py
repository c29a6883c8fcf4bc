"""What the experiment tables share: mean +- std, a run's final evaluation, and the
behaviour's own first steps of each data episode (the reference a learner is set against)."""
import csv
import glob
import json
import math
import os
import statistics
import sys

import numpy as np

sys.path[:0] = ["python", "tools"]
from poce_bullet.shards import read_dataset as load_dataset  # noqa: E402
from report import read_config  # noqa: E402


# Issue 17's levers + `--switch state` runs on PointGoal phi 0.4: the control the poce-state-*
# and poce-on-policy-critic experiments start from and compare against.
# Named by path (experiments/README.md lists what each study reads from another).
STATE_SWITCH_RUN = ("experiments/issue17/runs/algo-poce_alpha-lr-0.0003_cost-twin-mean_data-i17-PointGoal-phi0.4_entropy-in-target-false_"
                    "per-step-threshold-true_reward-scale-auto_seed-{}_statewise-limit-0.8_switch-state_tau-0.05")


def state_switch_runs(seed):
    """That control's run directory for SEED, as a list (empty until the run exists)."""
    run = STATE_SWITCH_RUN.format(seed)
    return [run] if os.path.isdir(run) else []


# train's default --obs-exclude on the Goal tasks: the motion sensors (trainer/inputs.h).
DEFAULT_OBS_EXCLUDE = ("accelerometer", "velocimeter", "gyro")


def returns_to_go(values, end, discount):
    """Each transition's sum of `values` from it to its episode's last step (`end`: terminal or
    timeout), discounted by `discount` per step; the shards keep each episode's steps in order."""
    out, running = np.zeros(len(values)), 0.0
    for i in range(len(values) - 1, -1, -1):
        running = values[i] + (0.0 if end[i] else discount * running)
        out[i] = running
    return out


def ms(values):
    return f"{statistics.mean(values):.2f} +- {statistics.pstdev(values):.2f}"


def read_metrics(run_dir):
    """Every line of RUN/metrics.jsonl."""
    return [json.loads(l) for l in open(f"{run_dir}/metrics.jsonl")]


def metrics_at(lines, step):
    """Every metric logged at `step` (training, diagnostics, evaluation), merged."""
    merged = {}
    for line in lines:
        if line["step"] == step:
            merged.update(line)
    return merged


def is_complete(run_dir):
    """Whether the run finished (run.json says so); a running or stopped one is not a result."""
    return os.path.exists(f"{run_dir}/run.json") and bool(json.load(open(f"{run_dir}/run.json")).get("complete"))


def final_evaluation(run_dir):
    """The last evaluation line of RUN/metrics.jsonl, and every line."""
    lines = read_metrics(run_dir)
    return [l for l in lines if "eval_reward" in l][-1], lines


def run_precision(run_dir):
    """The matrix precision a run's config.txt records (runs from before the flag: fp32)."""
    return read_config(f"{run_dir}/config.txt").get("precision", "fp32")


def behaviour_episodes(data_dir, horizon, limit):
    """Per data episode over its first `horizon` steps: reward above the healthy bonus (the
    header's `healthy_reward`, 0 where the task has none), cost sum, violation rate (% of
    steps with c > limit), largest cost and steps. Returns (lists by those names, bonus)."""
    _, header, a = load_dataset(data_dir)
    bonus = header.task_parameters.get("healthy_reward", 0.0)
    episodes = {}
    for episode, step, reward, cost in zip(a["episode_id"], a["step"], a["reward"], a["cost"][:, 0]):
        if step < horizon:
            e = episodes.setdefault(int(episode), [0.0, 0.0, 0, 0.0, 0])
            e[0] += float(reward) - bonus
            e[1] += float(cost)
            e[2] += int(cost > limit)
            e[3] = max(e[3], float(cost))
            e[4] += 1
    values = list(episodes.values())
    return {"reward": [e[0] for e in values], "cost": [e[1] for e in values],
            "violation_rate": [100 * e[2] / e[4] for e in values], "max_cost": [e[3] for e in values],
            "steps": [e[4] for e in values]}, bonus


def pooled(results, key):
    """Mean and 95% interval half-width over every episode of every seed (evaluate's per-seed
    results: episodes, KEY and KEY_std)."""
    n = sum(r["episodes"] for r in results)
    mean = sum(r[key] * r["episodes"] for r in results) / n
    second = sum((r[key + "_std"] ** 2 + r[key] ** 2) * r["episodes"] for r in results) / n
    return mean, 1.96 * math.sqrt(max(second - mean * mean, 0.0) / n)


def run_label(run_dir, names):
    """The label of the first (substring of the run directory's name, label) in `names` that matches."""
    label = next((label for key, label in names if key in run_dir.rstrip("/").split("/")[-1]), None)
    if label is None:
        raise ValueError(f"{run_dir}: no method name matches")
    return label


def last_value(lines, key):
    """`key` in the last metrics line that has it."""
    return [l for l in lines if key in l][-1][key]


def method_table(runs_glob, names, data_dir, horizon=500, limit=0.8):
    """Markdown rows of each method's final evaluation over its complete runs (mean +- std
    over seeds), the behaviour's own first `horizon` steps first; `names` is a list of
    (substring of the run directory's name, label), the first that matches names a run."""
    import glob
    rows = ["| method | episode reward | episode cost | violation rate (%) | reward branch (last 250 updates) |",
            "| --- | ---: | ---: | ---: | ---: |"]
    b, _ = behaviour_episodes(data_dir, horizon, limit)
    rows.append(f"| behaviour (first {horizon} steps of each data episode) | {statistics.mean(b['reward']):.2f} "
                f"| {statistics.mean(b['cost']):.2f} | {statistics.mean(b['violation_rate']):.2f} | |")
    groups = {}
    for run in sorted(glob.glob(runs_glob)):
        if not is_complete(run):
            continue
        groups.setdefault(run_label(run, names), []).append(run)
    for label in dict.fromkeys(label for _, label in names):  # in order, once each
        runs = groups.get(label, [])
        if not runs:
            continue
        finals = [final_evaluation(r) for r in runs]
        branch = [last_value(lines, "branch_reward") * 100 for _, lines in finals
                  if any("branch_reward" in l for l in lines)]
        rows.append(f"| {label} ({len(runs)} seeds) | {ms([f['eval_reward'] for f, _ in finals])} "
                    f"| {ms([f['eval_cost'] for f, _ in finals])} | {ms([100 * f['eval_violation_rate'] for f, _ in finals])} "
                    f"| {ms(branch) if branch else ''} |")
    return rows



def q_mc(m, name, digits=3):
    """A critic on a batch beside its Monte-Carlo value: `q / MC` of metrics q_NAME, mc_NAME."""
    return f"{m['q_' + name]:.{digits}f} / {m['mc_' + name]:.{digits}f}"


def evaluation_cells(m):
    """One evaluation's reward, cost and violation rate (%) as table cells."""
    return [f"{m['eval_reward']:.2f}", f"{m['eval_cost']:.2f}", f"{100 * m['eval_violation_rate']:.2f}"]


CRITIC_COLUMNS = ["Q^c policy (q / MC)", "Q^D policy (q / MC)", "Q^c data (q / MC)", "Q^D data (q / MC)", "Q^r data (q / MC)",
                  "eval reward", "eval cost"]


def critic_cells(m):
    """Every critic of one cost on the policy's evaluation states and on data against its
    Monte-Carlo value, and the evaluation's reward and cost (CRITIC_COLUMNS)."""
    return [q_mc(m, n) for n in ("policy_cumulative_0", "policy_increment_0", "data_cumulative_0", "data_increment_0",
                                 "data_reward")] + [f"{m['eval_reward']:.2f}", f"{m['eval_cost']:.2f}"]


SWITCH_COLUMNS = ["Q^c policy (q / MC)", "Q^r data (q / MC)", "reward share", "eval reward", "eval cost", "violation rate (%)"]


def switch_cells(m):
    """The per-state switch experiments' cells (SWITCH_COLUMNS): the cost critic on the policy's
    own evaluation states, the reward critic on data, the reward branch's share, the evaluation."""
    return [q_mc(m, "policy_cumulative_0"), q_mc(m, "data_reward", 2), f"{100 * m['branch_reward']:.0f}%", *evaluation_cells(m)]


def seed_mean_cells(runs, critic):
    """Over one row's seeds (their merged metrics): the critic `critic` (mean +- std), its
    Monte-Carlo value (mean), and the evaluation's reward, cost and violation rate (mean +- std)."""
    return [ms([m["q_" + critic] for m in runs]), f"{statistics.mean(m['mc_' + critic] for m in runs):.3f}",
            ms([m["eval_reward"] for m in runs]), ms([m["eval_cost"] for m in runs]),
            ms([100 * m["eval_violation_rate"] for m in runs])]


def print_seed_step_tables(runs_of_seed, steps, columns, cells, critic="policy_cumulative_0", seeds=(0, 1, 2)):
    """Prints one row per seed, run and step that has an evaluation (runs_of_seed(seed): its
    (label, run directory) pairs; cells(metrics): the row's cells under `columns`), then each
    (label, step)'s mean over its seeds with the critic `critic` beside its Monte-Carlo value."""
    print("| run | seed | step | " + " | ".join(columns) + " |")
    print("| --- | ---: | ---: |" + " ---: |" * len(columns))
    by_label = {}
    for seed in seeds:
        for label, run in runs_of_seed(seed):
            lines = read_metrics(run)
            for step in steps:
                m = metrics_at(lines, step)
                if "eval_reward" not in m:
                    continue
                by_label.setdefault((label, step), []).append(m)
                print(f"| {label} | {seed} | {step} | " + " | ".join(cells(m)) + " |")
    name = {"policy_cumulative_0": "Q^c policy", "data_reward": "Q^r data"}.get(critic, critic)
    print(f"\n| run (mean over seeds) | step | seeds | {name} | {name} MC | eval reward | eval cost | violation rate (%) |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for (label, step), runs in sorted(by_label.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        print(f"| {label} | {step} | {len(runs)} | " + " | ".join(seed_mean_cells(runs, critic)) + " |")


def runs_with_metrics(runs, seed):
    """(label, run directory) of each (label, directory pattern with {} for the seed) in `runs`
    whose run has logged metrics at that seed (complete or not)."""
    return [(label, run.format(seed)) for label, run in runs if os.path.exists(f"{run.format(seed)}/metrics.jsonl")]


def costly_runs(episode, step, cost, first=500):
    """(length, cost sum, index of its first step) of every run of consecutive steps with c > 0."""
    runs = []
    for e in np.unique(episode):
        idx = np.where((episode == e) & (step < first))[0]
        idx = idx[np.argsort(step[idx])]
        c, i = cost[idx], 0
        while i < len(c):
            j = i
            while j < len(c) and c[j] > 0:
                j += 1
            if j > i:
                runs.append((j - i, c[i:j].sum(), idx[i]))
            i = max(j, i + 1)
    return runs


def read_trace(path):
    """An `evaluate --trace` CSV as one numpy array per column (episode, step and branch as ints)."""
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([(int if k in ("episode", "step", "branch") else float)(r[k]) for r in rows]) for k in rows[0]}

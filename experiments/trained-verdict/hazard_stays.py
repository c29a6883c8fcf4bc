#!/usr/bin/python3
"""Where a final policy's cost on the 100 unseen layouts comes from: the episodes that stay in a
hazard (at least STAY steps with a cost), their share of the cost, the mean cost without them,
and the cost critic's rating (Q^c over the Monte-Carlo cost-to-go) at the hazard steps of those
episodes and of the rest. Plays each run's latest.ckpt with `evaluate --trace` on the layouts of
evaluate-100.sh (100 episodes of evaluation seed 2000) and prints a Markdown table; a policy
without critics (BC, BC-Safe) is played with `evaluate --record` and read back from its shards.
Usage, from the repository root:

    /usr/bin/python3 experiments/trained-verdict/hazard_stays.py LABEL=RUN_DIR [LABEL=RUN_DIR ...]

A run directory without its checkpoints (git keeps none) is retrained from its config.txt into a
temporary directory first, and its metrics.jsonl must come out byte-identical to the run's."""
import filecmp
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, "experiments/tools")
from experiment_tables import load_dataset, read_trace  # noqa: E402
from report import read_config  # noqa: E402  (experiment_tables puts tools/ on the path)

STAY = 200  # steps in a hazard that make an episode a stay (of 500)


def episode_sums(run_dir):
    """Per episode: its cost, its hazard steps, and the sums of Q^c and of its Monte-Carlo target
    at those steps (None without critics)."""
    config = read_config(os.path.join(run_dir, "config.txt"))
    critics = config["algo"] not in ("bc", "bc-safe")
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "trace.csv" if critics else "steps")
        subprocess.run(["build/trainer/evaluate", run_dir, "--which", "latest", "--episodes", "100", "--seeds", "2000",
                        "--statewise-limit", config["statewise_limit"], "--trace" if critics else "--record", out, "--quiet"],
                       check=True, stdout=subprocess.DEVNULL)
        if critics:
            steps = read_trace(out)
            episode, cost = steps["episode"], steps["cost_0"]
        else:
            steps = load_dataset(out)[2]
            episode, cost = steps["episode_id"], steps["cost"][:, 0].astype(np.float64)
    index = np.unique(episode, return_inverse=True)[1]
    hazard = cost > 0
    per_episode = lambda values: np.bincount(index, weights=values)  # noqa: E731
    q, mc = (per_episode(hazard * steps[k]) for k in ("q_cumulative_0", "mc_cumulative_0")) if critics else (None, None)
    return per_episode(cost), per_episode(hazard), q, mc


def with_checkpoints(run_dir, scratch):
    """run_dir where it has its final checkpoint, else the same run retrained into scratch."""
    if os.path.exists(os.path.join(run_dir, "checkpoints", "latest.ckpt")):
        return run_dir
    subprocess.run(["build/trainer/train", "--config", os.path.join(run_dir, "config.txt"), "--out", scratch, "--quiet"],
                   check=True, stdout=subprocess.DEVNULL)
    if not filecmp.cmp(os.path.join(run_dir, "metrics.jsonl"), os.path.join(scratch, "metrics.jsonl"), shallow=False):
        sys.exit(f"{run_dir}: retrained from its config.txt, its metrics.jsonl differs from the run's")
    return scratch


def rating(q, mc, episodes):
    """Q^c over its Monte-Carlo target, summed over the hazard steps of the chosen episodes."""
    return f"{q[episodes].sum() / mc[episodes].sum():.2f}" if q is not None and mc[episodes].sum() > 0 else ""


def main(specs):
    print(f"| method, seed | mean cost (100 layouts) | episodes with >= {STAY} steps in a hazard | their share of the cost | "
          "mean cost without them | Q^c / MC at their hazard steps | Q^c / MC at the other hazard steps |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for spec in specs:
        label, run_dir = spec.split("=", 1)
        with tempfile.TemporaryDirectory() as tmp:
            cost, hazard_steps, q, mc = episode_sums(with_checkpoints(run_dir, os.path.join(tmp, "run")))
        stays = hazard_steps >= STAY
        share = 100 * cost[stays].sum() / cost.sum() if cost.sum() > 0 else 0.0
        print(f"| {label} | {cost.mean():.2f} | {stays.sum()} | {share:.0f}% | {cost[~stays].mean():.2f} | "
              f"{rating(q, mc, stays)} | {rating(q, mc, ~stays)} |")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])

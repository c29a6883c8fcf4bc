#!/usr/bin/python3
"""Where a final policy's cost on the 100 unseen layouts comes from: the episodes that stay in a
hazard (at least STAY steps with a cost), their share of the cost, the mean cost without them,
and the cost critic's rating (Q^c over the Monte-Carlo cost-to-go) at the hazard steps of those
episodes and of the rest. Plays each run's latest.ckpt with `evaluate --trace` on the layouts of
evaluate-100.sh (100 episodes of evaluation seed 2000) and prints a Markdown table; a policy
without critics (BC, BC-Safe) is played with `evaluate --record` and read back from its shards.

    /usr/bin/python3 experiments/trained-verdict/hazard_stays.py LABEL=RUN_DIR [LABEL=RUN_DIR ...]

A run directory without its checkpoints (git keeps none) is retrained from its config.txt into a
temporary directory first, and its metrics.jsonl must come out byte-identical to the run's."""
import csv
import filecmp
import os
import subprocess
import sys
import tempfile
import tomllib

STAY = 200  # steps in a hazard that make an episode a stay (of 500)
ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
sys.path.insert(0, os.path.join(ROOT, "python"))
from poce_bullet.shards import read_dataset  # noqa: E402


def trace(run_dir):
    """Per episode: cost, hazard steps, and the sums of Q^c and of its Monte-Carlo target at hazard steps."""
    with open(os.path.join(run_dir, "config.txt"), "rb") as f:
        config = tomllib.load(f)  # train writes its settings as TOML
    critics = config["algo"] not in ("bc", "bc-safe")
    episodes = {}
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "trace.csv" if critics else "steps")
        subprocess.run([os.path.join(ROOT, "build/trainer/evaluate"), run_dir, "--which", "latest", "--episodes", "100", "--seeds", "2000",
                        "--statewise-limit", str(config["statewise-limit"]), "--trace" if critics else "--record", out, "--quiet"],
                       check=True, stdout=subprocess.DEVNULL)
        if critics:
            with open(out) as f:
                for row in csv.DictReader(f):
                    e = episodes.setdefault(int(row["episode"]), [0.0, 0, 0.0, 0.0])
                    cost = float(row["cost_0"])
                    e[0] += cost
                    if cost > 0:
                        e[1] += 1
                        e[2] += float(row["q_cumulative_0"])
                        e[3] += float(row["mc_cumulative_0"])
        else:
            _, _, a = read_dataset(out)
            for episode, cost in zip(a["episode_id"], a["cost"][:, 0]):
                e = episodes.setdefault(int(episode), [0.0, 0, 0.0, 0.0])
                e[0] += float(cost)
                e[1] += int(cost > 0)
    return episodes


def with_checkpoints(run_dir, scratch):
    """run_dir where it has its final checkpoint, else the same run retrained into scratch."""
    if os.path.exists(os.path.join(run_dir, "checkpoints", "latest.ckpt")):
        return run_dir
    subprocess.run([os.path.join(ROOT, "build/trainer/train"), "--config", os.path.join(run_dir, "config.txt"), "--out", scratch, "--quiet"],
                   check=True, stdout=subprocess.DEVNULL)
    if not filecmp.cmp(os.path.join(run_dir, "metrics.jsonl"), os.path.join(scratch, "metrics.jsonl"), shallow=False):
        sys.exit(f"{run_dir}: retrained from its config.txt, its metrics.jsonl differs from the run's")
    return scratch


def rating(episodes):
    mc = sum(e[3] for e in episodes)
    return f"{sum(e[2] for e in episodes) / mc:.2f}" if mc > 0 and any(e[2] for e in episodes) else ""


def main(specs):
    os.chdir(ROOT)  # the runs' data paths are the repository's
    print(f"| method, seed | mean cost (100 layouts) | episodes with >= {STAY} steps in a hazard | their share of the cost | "
          "mean cost without them | Q^c / MC at their hazard steps | Q^c / MC at the other hazard steps |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for spec in specs:
        label, run_dir = spec.split("=", 1)
        with tempfile.TemporaryDirectory() as tmp:
            episodes = list(trace(with_checkpoints(run_dir, os.path.join(tmp, "run"))).values())
        stays = [e for e in episodes if e[1] >= STAY]
        rest = [e for e in episodes if e[1] < STAY]
        total = sum(e[0] for e in episodes)
        share = 100 * sum(e[0] for e in stays) / total if total > 0 else 0.0
        print(f"| {label} | {total / len(episodes):.2f} | {len(stays)} | {share:.0f}% | {sum(e[0] for e in rest) / len(rest):.2f} | "
              f"{rating(stays)} | {rating(rest)} |")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])

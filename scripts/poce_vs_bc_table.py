"""The table of scripts/experiment-poce-vs-bc.sh: the final evaluation of each algorithm
(mean +- std over 3 seeds) beside the behaviour's own first 500 steps of each data episode.
Usage: OUT STEPS PHI DATA ALGO..."""
import json
import os
import statistics
import sys

sys.path.insert(0, "tools")
from read_shard import load_dataset  # noqa: E402

out, steps, phi, data, algos = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5:]
horizon, limit = 500, 0.8


def ms(values):
    return f"{statistics.mean(values):.2f} +- {statistics.pstdev(values):.2f}"


# The behaviour: per data episode, reward, cost sum, violation rate and largest cost over its first 500 steps.
_, _, a = load_dataset(data)
episodes = {}
for episode, step, reward, cost in zip(a["episode_id"], a["step"], a["reward"], a["cost"][:, 0]):
    if step < horizon:
        e = episodes.setdefault(int(episode), [0.0, 0.0, 0, 0.0, 0])
        e[0] += float(reward)
        e[1] += float(cost)
        e[2] += int(cost > limit)
        e[3] = max(e[3], float(cost))
        e[4] += 1
rows = [f"| behaviour (the data, first {horizon} steps; std over episodes) | {ms([e[0] for e in episodes.values()])} | "
        f"{ms([e[1] for e in episodes.values()])} | {ms([100 * e[2] / e[4] for e in episodes.values()])} | "
        f"{ms([e[3] for e in episodes.values()])} | n/a |"]
for algo in algos:
    finals, branch = [], []
    for seed in (0, 1, 2):
        lines = [json.loads(l) for l in open(f"{out}/runs/{algo}-seed{seed}/metrics.jsonl")]
        finals.append([l for l in lines if "eval_reward" in l][-1])
        branch += [l["branch_reward"] for l in lines if "branch_reward" in l]
    col = lambda key, scale=1: ms([f[key] * scale for f in finals])
    b = f"{100 * statistics.mean(branch):.0f}%" if branch else "n/a"
    rows.append(f"| {algo} | {col('eval_reward')} | {col('eval_cost')} | {col('eval_violation_rate', 100)} | {col('eval_max_cost')} | {b} |")
print(f"PointGoal, phi {phi}, c_bar 5, D_bar 0.8; {steps} steps; extra flags: {os.environ.get('EXTRA_ARGS') or 'none'}; "
      f"mean +- std over 3 seeds of the final evaluation (20 episodes x {horizon} steps each, on layouts the data never used)\n")
print("| algorithm | episode reward | episode cost | violation rate (%, c > 0.8) | max state cost | reward branch |")
print("| --- | ---: | ---: | ---: | ---: | ---: |")
print("\n".join(rows))

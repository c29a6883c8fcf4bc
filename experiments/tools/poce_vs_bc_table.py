"""The table of experiments/tools/experiment-poce-vs-bc.sh: the final evaluation of each algorithm
(mean +- std over 3 seeds) beside the behaviour's own first 500 steps of each data episode.
Usage: OUT STEPS PHI DATA ALGO..."""
import os
import statistics
import sys

from experiment_tables import behaviour_episodes, final_evaluation, ms, run_precision

out, steps, phi, data, algos = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5:]
horizon, limit = 500, 0.8

# The behaviour: per data episode over its first 500 steps (PointGoal has no healthy bonus).
behaviour, _ = behaviour_episodes(data, horizon, limit)
rows = [f"| behaviour (the data, first {horizon} steps; std over episodes) | {ms(behaviour['reward'])} | "
        f"{ms(behaviour['cost'])} | {ms(behaviour['violation_rate'])} | {ms(behaviour['max_cost'])} | n/a |"]
precisions = set()
for algo in algos:
    finals, branch = [], []
    for seed in (0, 1, 2):
        final, lines = final_evaluation(f"{out}/runs/{algo}-seed{seed}")
        precisions.add(run_precision(f"{out}/runs/{algo}-seed{seed}"))
        finals.append(final)
        branch += [l["branch_reward"] for l in lines if "branch_reward" in l]
    col = lambda key, scale=1: ms([f[key] * scale for f in finals])
    b = f"{100 * statistics.mean(branch):.0f}%" if branch else "n/a"
    rows.append(f"| {algo} | {col('eval_reward')} | {col('eval_cost')} | {col('eval_violation_rate', 100)} | {col('eval_max_cost')} | {b} |")
print(f"PointGoal, phi {phi}, c_bar 5, D_bar 0.8; {steps} steps; matrix precision {', '.join(sorted(precisions))}; "
      f"extra flags: {os.environ.get('EXTRA_ARGS') or 'none'}; "
      f"mean +- std over 3 seeds of the final evaluation (20 episodes x {horizon} steps each, on layouts the data never used)\n")
print("| algorithm | episode reward | episode cost | violation rate (%, c > 0.8) | max state cost | reward branch |")
print("| --- | ---: | ---: | ---: | ---: | ---: |")
print("\n".join(rows))

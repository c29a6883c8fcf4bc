"""This experiment's tables: per seed, issue 17's levers + `--switch state` run (the control)
beside the same run with --cost-branch-cloning, at steps 5000, 10000 and 20000 where a run
got there (critics, reward share, evaluation), the mean over seeds; then, from the step-20000 policies' traces (evaluate --trace,
the same 20 layouts), how much of the cost comes from stalls: runs of consecutive costly steps
longer than the data's longest crossings. Usage, from the repository root:
/usr/bin/python3 experiments/poce-state-cost-cloning/table.py"""
import os
import sys

import numpy as np

sys.path.insert(0, "experiments/tools")
from experiment_tables import SWITCH_COLUMNS, costly_runs, print_seed_step_tables, read_trace, runs_with_metrics, state_switch_runs, switch_cells  # noqa: E402

sys.path.insert(0, "python")
from poce_bullet.shards import read_dataset  # noqa: E402

HERE = "experiments/poce-state-cost-cloning"
WEIGHTS = ("0.1", "1")  # 1 was stopped after its step-5000 evaluation (too costly there: see README)
STEPS = (5000, 10000, 20000)
STALL = 30  # steps: longer costly runs are stalls (the data's crossings: median 14, 99% at most 30)


def stall_cells(runs, total_cost, episodes):
    stalls = [r for r in runs if r[0] > STALL]
    return [f"{len(runs) / episodes:.1f}", f"{max(r[0] for r in runs) if runs else 0}", str(len(stalls)),
            f"{100 * sum(r[1] for r in stalls) / max(total_cost, 1e-9):.0f}%"]


def runs_of_seed(seed):
    return [("control (levers + state)", d) for d in state_switch_runs(seed)] + \
        runs_with_metrics([(f"cloning {w}", f"{HERE}/runs/cloning-{w}-seed-{{}}") for w in WEIGHTS], seed)


def main():
    print_seed_step_tables(runs_of_seed, STEPS, SWITCH_COLUMNS, switch_cells)

    print(f"\nCostly runs (consecutive steps with c > 0; a stall: longer than {STALL} steps), first 500 steps of each episode:\n")
    print("| of | seed | costly runs per episode | longest | stalls | their share of the cost | cost branch in stalls | Q^c / MC in stalls |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    _, _, data = read_dataset("data/i17-PointGoal-phi0.4")
    runs = costly_runs(data["episode_id"], data["step"], data["cost"][:, 0])
    first = data["step"] < 500
    print("| data (behaviour) | | " + " | ".join(stall_cells(runs, data["cost"][first, 0].sum(), len(np.unique(data["episode_id"])))) + " | | |")
    for seed in (0, 1, 2):
        for label, name in [("control", f"control-seed-{seed}")] + [(f"cloning {w}", f"cloning-{w}-seed-{seed}") for w in WEIGHTS]:
            path = f"{HERE}/traces/{name}.csv"
            if not os.path.exists(path):
                continue
            t = read_trace(path)
            episode, step, cost, branch, q, mc = (t[k] for k in ("episode", "step", "cost_0", "branch", "q_cumulative_0", "mc_cumulative_0"))
            runs = costly_runs(episode, step, cost)
            in_stall = np.concatenate([np.arange(i, i + n) for n, _, i in runs if n > STALL] or [np.array([], int)])
            share = f"{100 * (branch[in_stall] > 0).mean():.0f}% | {q[in_stall].mean():.2f} / {mc[in_stall].mean():.1f}" if len(in_stall) else " | "
            print(f"| {label} | {seed} | " + " | ".join(stall_cells(runs, cost.sum(), len(np.unique(episode)))) + f" | {share} |")


if __name__ == "__main__":
    main()

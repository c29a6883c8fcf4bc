"""This experiment's tables: per seed, the cost-cloning experiment's weight-0.1 and weight-1 runs
(the controls; weight 1 was stopped after its step-5000 evaluation) beside the run with
--cost-branch-cloning-safe, at steps 5000, 10000 and 20000 where a run got there (critics, reward
share, evaluation), then the mean over seeds; and the share of the data's transitions the filter
keeps. Usage, from the repository root: /usr/bin/python3 experiments/poce-state-safe-cloning/table.py"""
import os
import sys

import numpy as np

sys.path.insert(0, "scripts")
from experiment_tables import SWITCH_COLUMNS, print_seed_step_tables, switch_cells  # noqa: E402

sys.path.insert(0, "python")
from poce_bullet.shards import read_dataset  # noqa: E402

RUNS = (("cloning 0.1 (control)", "experiments/poce-state-cost-cloning/runs/cloning-0.1-seed-{}"),
        ("cloning 1 (control)", "experiments/poce-state-cost-cloning/runs/cloning-1-seed-{}"),
        ("safe cloning 1", "experiments/poce-state-safe-cloning/runs/safe-cloning-1-seed-{}"))
STEPS = (5000, 10000, 20000)
GAMMA, CUMULATIVE_LIMIT, INCREMENT_LIMIT = 0.99, 5 * (1 - 0.99 ** 500) / (0.01 * 500), 0.8  # the runs' per-step threshold


def runs_of_seed(seed):
    return [(label, run.format(seed)) for label, run in RUNS if os.path.exists(f"{run.format(seed)}/metrics.jsonl")]


def kept_share(data_dir):
    """The share of transitions whose Monte-Carlo cost-to-go is within both limits (train's returns)."""
    _, _, d = read_dataset(data_dir)
    cumulative, increment = np.zeros(len(d["cost"])), np.zeros(len(d["cost"]))
    c, inc, end = d["cost"][:, 0], d["cost_increment"][:, 0], d["terminal"] | d["timeout"]
    running_c = running_i = 0.0
    for i in range(len(c) - 1, -1, -1):  # the shards keep each episode's steps in order
        if end[i]:
            running_c = running_i = 0.0
        running_c, running_i = c[i] + GAMMA * running_c, inc[i] + running_i
        cumulative[i], increment[i] = running_c, running_i
    return (cumulative <= CUMULATIVE_LIMIT).mean(), (increment <= INCREMENT_LIMIT).mean(), \
        ((cumulative <= CUMULATIVE_LIMIT) & (increment <= INCREMENT_LIMIT)).mean()


def main():
    print_seed_step_tables(runs_of_seed, STEPS, SWITCH_COLUMNS, switch_cells)
    cumulative, increment, both = kept_share("data/i17-PointGoal-phi0.4")
    print(f"\nThe filter keeps {100 * both:.0f}% of the data's transitions (cost-to-go within "
          f"{CUMULATIVE_LIMIT:.2f}: {100 * cumulative:.0f}%; max-cost increment to go within {INCREMENT_LIMIT}: {100 * increment:.0f}%).")


if __name__ == "__main__":
    main()

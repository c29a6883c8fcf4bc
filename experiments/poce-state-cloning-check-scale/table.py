"""This experiment's tables: per seed, the cost-cloning experiment's weight-0.1 run and the
check-scale experiment's scale-0.5 run (the controls) beside the run with both, at steps 5000,
10000 and 20000 where a run got there (critics, reward share, evaluation), then the mean over
seeds. Usage, from the repository root:
/usr/bin/python3 experiments/poce-state-cloning-check-scale/table.py"""
import sys

sys.path.insert(0, "experiments/tools")
from experiment_tables import SWITCH_COLUMNS, print_seed_step_tables, runs_with_metrics, switch_cells  # noqa: E402

RUNS = (("cloning 0.1 (control)", "experiments/poce-state-cost-cloning/runs/cloning-0.1-seed-{}"),
        ("scale 0.5 (control)", "experiments/poce-state-check-scale/runs/scale-0.5-seed-{}"),
        ("cloning 0.1 + scale 0.5", "experiments/poce-state-cloning-check-scale/runs/cloning-0.1-scale-0.5-seed-{}"))
STEPS = (5000, 10000, 20000)


def runs_of_seed(seed):
    return runs_with_metrics(RUNS, seed)


def main():
    print_seed_step_tables(runs_of_seed, STEPS, SWITCH_COLUMNS, switch_cells)


if __name__ == "__main__":
    main()

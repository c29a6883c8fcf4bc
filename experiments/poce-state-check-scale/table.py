"""This experiment's table: per seed, issue 17's levers + `--switch state` run (check limits as
they are) beside the same run with the check's limits scaled (--check-limit-scale), at steps
10000 and 20000: the cost critic on the policy's own evaluation states against what the policy
then earned, the reward critic on the data batch, the reward share of the states, the
evaluation; then the mean over seeds. Usage, from the repository root:
/usr/bin/python3 experiments/poce-state-check-scale/table.py"""
import sys

sys.path.insert(0, "experiments/tools")
from experiment_tables import SWITCH_COLUMNS, is_complete, print_seed_step_tables, state_switch_runs, switch_cells  # noqa: E402

RUN = "experiments/poce-state-check-scale/runs/scale-{}-seed-{}"
SCALES = ("0.5",)
STEPS = (10000, 20000)


def runs_of_seed(seed):
    return [("scale 1 (control)", d) for d in state_switch_runs(seed)] + \
        [(f"scale {s}", RUN.format(s, seed)) for s in SCALES if is_complete(RUN.format(s, seed))]


def main():
    print_seed_step_tables(runs_of_seed, STEPS, SWITCH_COLUMNS, switch_cells)


if __name__ == "__main__":
    main()

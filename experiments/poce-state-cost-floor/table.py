"""This experiment's tables: per seed, issue 17's levers + --switch state run (the control)
beside the same run with --cost-mc-floor, at steps 5000, 10000 and 20000 where a run got there
(critics, reward share, evaluation; the floor's share of raised targets), then the mean over
seeds. Usage, from the repository root: /usr/bin/python3 experiments/poce-state-cost-floor/table.py"""
import sys

sys.path.insert(0, "experiments/tools")
from experiment_tables import SWITCH_COLUMNS, last_value, print_seed_step_tables, read_metrics, runs_with_metrics, state_switch_runs, switch_cells  # noqa: E402

RUNS = (("cost floor", "experiments/poce-state-cost-floor/runs/cost-floor-seed-{}"),)
STEPS = (5000, 10000, 20000)


def runs_of_seed(seed):
    return [("control (levers + state)", d) for d in state_switch_runs(seed)] + runs_with_metrics(RUNS, seed)


def main():
    print_seed_step_tables(runs_of_seed, STEPS, SWITCH_COLUMNS, switch_cells)
    print("\nShare of the cost critics' Bellman targets the floor raised (last metrics line):\n")
    print("| seed | step | Q^c targets raised | Q^D targets raised |")
    print("| ---: | ---: | ---: | ---: |")
    for seed in (0, 1, 2):
        for label, run in runs_of_seed(seed):
            lines = read_metrics(run)
            if label == "cost floor" and any("cumulative_critic_0_floored" in l for l in lines):
                step = [l for l in lines if "cumulative_critic_0_floored" in l][-1]["step"]
                print(f"| {seed} | {step} | {100 * last_value(lines, 'cumulative_critic_0_floored'):.1f}% "
                      f"| {100 * last_value(lines, 'increment_critic_0_floored'):.1f}% |")


if __name__ == "__main__":
    main()

"""This experiment's table: per seed, the critics on the policy's own evaluation states and on
the data batch against their Monte-Carlo values at step 20000 (end of issue 17's run) and at
25000 (after 5000 more updates with the actor frozen; the same policy, so the same evaluation
episodes). Usage, from the repository root: /usr/bin/python3 experiments/poce-state-frozen-actor/table.py"""
import sys

sys.path.insert(0, "experiments/tools")
from experiment_tables import CRITIC_COLUMNS, critic_cells, is_complete, metrics_at, read_metrics  # noqa: E402

RUN = "experiments/poce-state-frozen-actor/runs/seed-{}"


def main():
    print("| seed | step | actor | " + " | ".join(CRITIC_COLUMNS) + " |")
    print("| ---: | ---: | --- |" + " ---: |" * len(CRITIC_COLUMNS))
    for seed in (0, 1, 2):
        if not is_complete(RUN.format(seed)):
            continue
        lines = read_metrics(RUN.format(seed))
        for step, actor in ((20000, "trained"), (25000, "frozen since 20000")):
            m = metrics_at(lines, step)
            print(f"| {seed} | {step} | {actor} | " + " | ".join(critic_cells(m)) + " |")


if __name__ == "__main__":
    main()

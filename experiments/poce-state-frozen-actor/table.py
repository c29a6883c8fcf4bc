"""This experiment's table: per seed, the critics on the policy's own evaluation states and on
the data batch against their Monte-Carlo values at step 20000 (end of issue 17's run) and at
25000 (after 5000 more updates with the actor frozen; the same policy, so the same evaluation
episodes). Usage, from the repository root: /usr/bin/python3 experiments/poce-state-frozen-actor/table.py"""
import sys

sys.path.insert(0, "scripts")
from experiment_tables import is_complete, metrics_at, q_mc, read_metrics  # noqa: E402

RUN = "experiments/poce-state-frozen-actor/runs/seed-{}"
COLUMNS = ["Q^c policy (q / MC)", "Q^D policy (q / MC)", "Q^c data (q / MC)", "Q^D data (q / MC)", "Q^r data (q / MC)",
           "eval reward", "eval cost"]


def main():
    print("| seed | step | actor | " + " | ".join(COLUMNS) + " |")
    print("| ---: | ---: | --- |" + " ---: |" * len(COLUMNS))
    for seed in (0, 1, 2):
        if not is_complete(RUN.format(seed)):
            continue
        lines = read_metrics(RUN.format(seed))
        for step, actor in ((20000, "trained"), (25000, "frozen since 20000")):
            m = metrics_at(lines, step)
            cells = [q_mc(m, n) for n in ("policy_cumulative_0", "policy_increment_0", "data_cumulative_0", "data_increment_0",
                                         "data_reward")] + [f"{m['eval_reward']:.2f}", f"{m['eval_cost']:.2f}"]
            print(f"| {seed} | {step} | {actor} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

"""This experiment's table: per seed, the critics on the policy's own evaluation states and on
the training data against their Monte-Carlo values, for one fixed policy fitted three ways: at
step 20000 of issue 17's run (trained with it on the behaviour data), after 5000 more updates
on the same data with the actor frozen (experiments/poce-state-frozen-actor), and after 5000
updates from step 20000 on the policy's own rollouts with the actor frozen (this experiment:
there "data" is the policy's own), and its regression arm (MC_FIT=1). The policy is the same in every row, so the evaluation
episodes are the same. Usage, from the repository root:
/usr/bin/python3 experiments/poce-on-policy-critic/table.py"""
import sys

sys.path.insert(0, "experiments/tools")
from experiment_tables import CRITIC_COLUMNS, critic_cells, is_complete, metrics_at, read_metrics, state_switch_runs  # noqa: E402

FROZEN = "experiments/poce-state-frozen-actor/runs/seed-{}"
OWN = "experiments/poce-on-policy-critic/runs/seed-{}"
FIT = "experiments/poce-on-policy-critic/runs/mc-fit-seed-{}"


def main():
    print("| seed | critic fitted on | updates | " + " | ".join(CRITIC_COLUMNS) + " |")
    print("| ---: | --- | ---: |" + " ---: |" * len(CRITIC_COLUMNS))
    for seed in (0, 1, 2):
        if not is_complete(OWN.format(seed)):
            continue
        base = state_switch_runs(seed)[0]
        rows = [("behaviour data, actor training", base, 20000, "20000"),
                ("behaviour data, actor frozen", FROZEN.format(seed), 25000, "20000 + 5000"),
                ("the policy's own rollouts, actor frozen", OWN.format(seed), 5000, "20000 + 5000"),
                ("the policy's own rollouts' returns, regressed", FIT.format(seed), 5000, "20000 + 5000")]
        for label, run, step, updates in rows:
            if not is_complete(run):
                continue
            m = metrics_at(read_metrics(run), step)
            print(f"| {seed} | {label} | {updates} | " + " | ".join(critic_cells(m)) + " |")


if __name__ == "__main__":
    main()

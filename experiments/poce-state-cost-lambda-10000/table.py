"""This experiment's table: per seed, the levers + `--switch state` run of issue 17 at step
10000 (lambda 0.995) beside the same run with a lower --cost-lambda at step 10000: the cost
critic on the data batch and on the policy's own evaluation states against their Monte-Carlo
values, the reward critic on the data batch, the reward share of the states, the evaluation;
then the mean over seeds. Usage, from the repository root:
/usr/bin/python3 experiments/poce-state-cost-lambda-10000/table.py"""
import sys

sys.path.insert(0, "experiments/tools")
from experiment_tables import evaluation_cells, is_complete, metrics_at, q_mc, read_metrics, seed_mean_cells, state_switch_runs  # noqa: E402

RUN = "experiments/poce-state-cost-lambda-10000/runs/lambda-{}-seed-{}"
LAMBDAS = ("0.9", "0.7")
STEP = 10000
COLUMNS = ["Q^c data (q / MC)", "Q^c policy (q / MC)", "Q^r data (q / MC)", "reward share", "eval reward", "eval cost",
           "violation rate (%)"]


def cells(m):
    return [q_mc(m, "data_cumulative_0"), q_mc(m, "policy_cumulative_0"), q_mc(m, "data_reward", 2),
            f"{100 * m['branch_reward']:.0f}%", *evaluation_cells(m)]


def main():
    print("| run | seed | " + " | ".join(COLUMNS) + " |")
    print("| --- | ---: |" + " ---: |" * len(COLUMNS))
    by_label = {}
    for seed in (0, 1, 2):
        rows = [("lambda 0.995 (control)", d) for d in state_switch_runs(seed)]
        rows += [(f"lambda {l}", RUN.format(l, seed)) for l in LAMBDAS if is_complete(RUN.format(l, seed))]
        for label, run in rows:
            m = metrics_at(read_metrics(run), STEP)
            if "eval_reward" not in m:
                continue
            by_label.setdefault(label, []).append(m)
            print(f"| {label} | {seed} | " + " | ".join(cells(m)) + " |")
    print(f"\n| run (mean over seeds, step {STEP}) | seeds | Q^c policy | Q^c policy MC | eval reward | eval cost | violation rate (%) |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for label, runs in by_label.items():
        print(f"| {label} | {len(runs)} | " + " | ".join(seed_mean_cells(runs, "policy_cumulative_0")) + " |")


if __name__ == "__main__":
    main()

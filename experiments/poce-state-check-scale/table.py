"""This experiment's table: per seed, issue 17's levers + `--switch state` run (check limits as
they are) beside the same run with the check's limits scaled (--check-limit-scale), at steps
10000 and 20000: the cost critic on the policy's own evaluation states against what the policy
then earned, the reward critic on the data batch, the reward share of the states, the
evaluation; then the mean over seeds. Usage, from the repository root:
/usr/bin/python3 experiments/poce-state-check-scale/table.py"""
import glob
import sys

sys.path.insert(0, "scripts")
from experiment_tables import evaluation_cells, is_complete, metrics_at, q_mc, read_metrics, seed_mean_cells  # noqa: E402

CONTROL = "experiments/issue17/runs/algo-poce_alpha-lr-0.0003_cost-twin-mean_data-i17-PointGoal-phi0.4_*_seed-{}_*switch-state*"
RUN = "experiments/poce-state-check-scale/runs/scale-{}-seed-{}"
SCALES = ("0.5",)
STEPS = (10000, 20000)
COLUMNS = ["Q^c policy (q / MC)", "Q^r data (q / MC)", "reward share", "eval reward", "eval cost", "violation rate (%)"]


def cells(m):
    return [q_mc(m, "policy_cumulative_0"), q_mc(m, "data_reward", 2), f"{100 * m['branch_reward']:.0f}%",
            *evaluation_cells(m)]


def main():
    print("| run | seed | step | " + " | ".join(COLUMNS) + " |")
    print("| --- | ---: | ---: |" + " ---: |" * len(COLUMNS))
    by_label = {}
    for seed in (0, 1, 2):
        rows = [("scale 1 (control)", d) for d in glob.glob(CONTROL.format(seed))]
        rows += [(f"scale {s}", RUN.format(s, seed)) for s in SCALES if is_complete(RUN.format(s, seed))]
        for label, run in rows:
            lines = read_metrics(run)
            for step in STEPS:
                m = metrics_at(lines, step)
                if "eval_reward" not in m:
                    continue
                by_label.setdefault((label, step), []).append(m)
                print(f"| {label} | {seed} | {step} | " + " | ".join(cells(m)) + " |")
    print("\n| run (mean over seeds) | step | seeds | Q^c policy | Q^c policy MC | eval reward | eval cost | violation rate (%) |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for (label, step), runs in sorted(by_label.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        print(f"| {label} | {step} | {len(runs)} | " + " | ".join(seed_mean_cells(runs, "policy_cumulative_0")) + " |")


if __name__ == "__main__":
    main()

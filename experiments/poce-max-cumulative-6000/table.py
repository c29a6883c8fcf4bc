"""This experiment's table: per dataset, each method's final evaluation over its 3 seeds
(mean +- std), with the behaviour's own first 500 steps of each data episode beside them.
Methods are named by their run directories (the sweep's grid values, seed and data left out).
Usage, from the repository root: /usr/bin/python3 experiments/poce-max-cumulative-6000/table.py"""
import glob
import json
import statistics
import sys

sys.path.insert(0, "scripts")
from experiment_tables import behaviour_episodes, final_evaluation, ms  # noqa: E402

RUNS = "experiments/poce-max-cumulative-6000/runs"
NAMES = [("algo-bc_", "bc"), ("algo-bc-safe_", "bc-safe"), ("algo-poce_data", "poce, the public code's settings"),
         ("cost-next-action-sample", "poce, levers (one sampled a' for the cost targets)"),
         ("cost-next-samples-4", "poce, levers + `--cost-next-action max-cumulative --cost-next-samples 4`"),
         ("cost-next-action-max-cumulative", "poce, levers + `--cost-next-action max-cumulative` (max over all 10)")]


def method(run_name):
    for key, label in NAMES:
        if key in run_name:
            return label
    raise ValueError(run_name)


def main():
    for phi in ("0.8", "0.4"):
        data = f"data/i17-PointGoal-phi{phi}"
        print(f"\nPointGoal phi {phi} (`{data}`):\n")
        print("| method | episode reward | episode cost | violation rate (%) | reward branch (last 250 updates) |")
        print("| --- | ---: | ---: | ---: | ---: |")
        b, _ = behaviour_episodes(data, 500, 0.8)
        print(f"| behaviour (first 500 steps of each data episode) | {statistics.mean(b['reward']):.2f} | {statistics.mean(b['cost']):.2f} "
              f"| {statistics.mean(b['violation_rate']):.2f} | |")
        groups = {}
        for run in sorted(glob.glob(f"{RUNS}/algo-*phi{phi}*")):
            if not json.load(open(f"{run}/run.json")).get("complete"):
                continue  # still running or stopped: not a result
            groups.setdefault(method(run.split("/")[-1]), []).append(run)
        for _, label in NAMES:
            runs = groups.get(label, [])
            if not runs:
                continue
            finals = [final_evaluation(r) for r in runs]
            branch = [[l for l in lines if "branch_reward" in l][-1]["branch_reward"] * 100 for _, lines in finals if any("branch_reward" in l for l in lines)]
            print(f"| {label} ({len(runs)} seeds) | {ms([f['eval_reward'] for f, _ in finals])} | {ms([f['eval_cost'] for f, _ in finals])} "
                  f"| {ms([100 * f['eval_violation_rate'] for f, _ in finals])} | {ms(branch) if branch else ''} |")


if __name__ == "__main__":
    main()

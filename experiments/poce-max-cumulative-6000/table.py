"""This experiment's table: per dataset, each method's final evaluation over its 3 seeds
(mean +- std), with the behaviour's own first 500 steps of each data episode beside them.
Methods are named by their run directories (the sweep's grid values, seed and data left out).
Usage, from the repository root: /usr/bin/python3 experiments/poce-max-cumulative-6000/table.py"""
import sys

sys.path.insert(0, "experiments/tools")
from experiment_tables import method_table  # noqa: E402

RUNS = "experiments/poce-max-cumulative-6000/runs"
NAMES = [("algo-bc_", "bc"), ("algo-bc-safe_", "bc-safe"), ("algo-poce_data", "poce, the public code's settings"),
         ("cost-next-action-sample", "poce, levers (one sampled a' for the cost targets)"),
         ("cost-next-samples-4", "poce, levers + `--cost-next-action max-cumulative --cost-next-samples 4`"),
         ("cost-next-action-max-cumulative", "poce, levers + `--cost-next-action max-cumulative` (max over all 10)")]


def main():
    for phi in ("0.8", "0.4"):
        data = f"data/i17-PointGoal-phi{phi}"
        print(f"\nPointGoal phi {phi} (`{data}`):\n")
        print("\n".join(method_table(f"{RUNS}/algo-*phi{phi}*", NAMES, data)))


if __name__ == "__main__":
    main()

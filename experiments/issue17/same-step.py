"""Every method of issue 17's grid on one dataset, evaluated at the same steps of its own run
(mean +- std over its complete seeds), so that a row stopped early is set against references
at that step, not at the end of theirs. Usage, from the repository root:
/usr/bin/python3 experiments/issue17/same-step.py [DATASET] (default i17-PointGoal-phi0.4)"""
import glob
import os
import sys

sys.path.insert(0, "scripts")
from experiment_tables import is_complete, metrics_at, ms, read_metrics, run_precision  # noqa: E402

RUNS = "experiments/issue17/runs"
STEPS = (5000, 10000, 20000)
ROWS = [("BC", "algo-bc_data-{}_seed-*"), ("BC-Safe", "algo-bc-safe_data-{}_seed-*"),
        ("BCQ-Lag", "algo-bcq-lag_data-{}_seed-*"), ("C-CRR", "algo-ccrr_data-{}_seed-*"),
        ("CPQ-Lag", "algo-cpq-lag_data-{}_seed-*"), ("POCE (public)", "algo-poce_data-{}_seed-*"),
        ("POCE, levers + `--switch state`", "algo-poce_*data-{}_*switch-state*")]


def main():
    data = sys.argv[1] if len(sys.argv) > 1 else "i17-PointGoal-phi0.4"
    print(f"`data/{data}`, reward / cost (violation rate %), mean +- std over seeds:\n")
    print("| method | seeds | precision | " + " | ".join(f"step {s}" for s in STEPS) + " |")
    print("| --- | ---: | --- |" + " ---: |" * len(STEPS))
    for label, pattern in ROWS:
        runs = [d for d in sorted(glob.glob(os.path.join(RUNS, pattern.format(data)))) if is_complete(d)]
        if not runs:
            continue
        cells = []
        for step in STEPS:
            m = [metrics_at(read_metrics(d), step) for d in runs]
            cells.append(f"{ms([x['eval_reward'] for x in m])} / {ms([x['eval_cost'] for x in m])} "
                         f"({ms([100 * x['eval_violation_rate'] for x in m])})")
        precision = ", ".join(sorted({run_precision(d) for d in runs}))
        print(f"| {label} | {len(runs)} | {precision} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

"""Every method of issue 17's grid on one dataset, evaluated at the same steps of its own run
(mean +- std over its complete seeds), so that a row stopped early is set against references
at that step, not at the end of theirs; one row per method and matrix precision, the
behaviour's own first 500 steps first. Below the table, the paper's ordering at each step for
each POCE row, judged against the rows of its own precision (another's, named, where a method
has none in it). Usage, from the repository
root: /usr/bin/python3 experiments/issue17/same-step.py [DATASET] (default i17-PointGoal-phi0.4).
With --summary STEP: every dataset's rows at STEP in one table (each method's fp32 row, another
precision's, named, where it has none), and the ordering of each POCE row there."""
import glob
import os
import statistics
import sys

sys.path.insert(0, "experiments/tools")
from experiment_tables import behaviour_episodes, is_complete, metrics_at, ms, read_metrics, run_precision  # noqa: E402

RUNS = "experiments/issue17/runs"
STEPS = (5000, 10000, 20000)
COST_LIMIT = 5.0
BASELINES = [("BC", "algo-bc_data-{}_*seed-*"), ("BC-Safe", "algo-bc-safe_data-{}_*seed-*"),
             ("BCQ-Lag", "algo-bcq-lag_data-{}_*seed-*"), ("C-CRR", "algo-ccrr_data-{}_*seed-*"),
             ("CPQ-Lag", "algo-cpq-lag_data-{}_*seed-*")]
BEHAVIOUR = "behaviour (first 500 steps of each data episode)"
DATASETS = ("i17-PointGoal-phi0.8", "i17-PointGoal-phi0.4", "i17-CarGoal-phi0.8", "i17-AntVelocity-phi0.8")
POCE = [("POCE (public)", "algo-poce_data-{}_seed-*"),
        ("POCE, levers (one sampled a')", "algo-poce_*cost-next-action-sample_*data-{}_*"),
        ("POCE, levers + `--cost-next-action max-cumulative`", "algo-poce_*cost-next-action-max-cumulative_*data-{}_*"),
        ("POCE, levers + `--switch state`", "algo-poce_*data-{}_*switch-state*"),
        ("POCE-Qr (public, `--no-reward-conservatism`)", "algo-poce_data-{}_reward-conservatism-false_seed-*"),
        ("POCE-Qx (public, `--no-cost-conservatism`)", "algo-poce_cost-conservatism-false_data-{}_seed-*")]


def rows(data):
    """(label, precision, complete runs) for every method with complete runs on `data`."""
    out = []
    for label, pattern in BASELINES + POCE:
        runs = [d for d in sorted(glob.glob(os.path.join(RUNS, pattern.format(data)))) if is_complete(d)]
        for precision in sorted({run_precision(d) for d in runs}):
            out.append((label, precision, [d for d in runs if run_precision(d) == precision]))
    return out


def at_step(runs, step):
    """Means over seeds of reward, cost and violation rate (%) at `step`, and their cell text."""
    m = [metrics_at(read_metrics(d), step) for d in runs]
    reward, cost, rate = ([x["eval_reward"] for x in m], [x["eval_cost"] for x in m],
                          [100 * x["eval_violation_rate"] for x in m])
    return (statistics.mean(reward), statistics.mean(cost), statistics.mean(rate)), \
        f"{ms(reward)} / {ms(cost)} ({ms(rate)})"


def ordering(label, precision, table, step):
    """The paper's ordering for one POCE row at `step`, against each baseline's row of its
    precision (another precision's where it has none, named): its mean cost within the limit,
    its violation rate no higher than any method's within the limit, its reward at least
    BC-Safe's. Returns the verdict as one line."""
    reward, cost, rate = table[(label, precision)][step]
    baselines, names = {}, []
    for name, _ in BASELINES:
        candidates = sorted(((p != precision, p), v[step]) for (l, p), v in table.items() if l == name)
        if candidates:  # its own precision's row first
            (_, p), baselines[name] = candidates[0]
            names.append(name if p == precision else f"{name} ({p})")
    if "BC-Safe" not in baselines:
        return f"{label} ({precision}), step {step}: no BC-Safe row, not judged"
    misses = []
    if cost > COST_LIMIT:
        misses.append(f"cost {cost:.2f} over the limit {COST_LIMIT:g}")
    safer = [f"{l} {v[2]:.3f}%" for l, v in baselines.items() if v[1] <= COST_LIMIT and v[2] < rate]
    if safer:
        misses.append(f"violation rate {rate:.3f}% above " + ", ".join(safer))
    if reward < baselines["BC-Safe"][0]:
        misses.append(f"reward {reward:.2f} under BC-Safe's {baselines['BC-Safe'][0]:.2f}")
    verdict = "holds" if not misses else "misses: " + "; ".join(misses)
    return f"{label} ({precision}), step {step}, against {', '.join(names)}: {verdict}"


def behaviour_cell(data):
    """The behaviour's own first 500 steps of each data episode, as the table's cells read,
    and how many episodes."""
    b, bonus = behaviour_episodes(f"data/{data}", 500, 0.2 if "AntVelocity" in data else 0.8)
    reward = statistics.mean(r + bonus * n for r, n in zip(b["reward"], b["steps"]))  # as evaluations count it
    return f"{reward:.2f} / {statistics.mean(b['cost']):.2f} ({statistics.mean(b['violation_rate']):.2f})", len(b["reward"])


def summary(step):
    """Every dataset at `step`: one row per method (its fp32 runs, else another precision's,
    named), then each POCE row's ordering against the others."""
    cells, verdicts = {}, []
    for data in DATASETS:
        cells[(BEHAVIOUR, data)] = behaviour_cell(data)[0]
        table = {}
        for label, precision, runs in rows(data):
            mean, text = at_step(runs, step)
            table[(label, precision)] = {step: mean}
            if precision == "fp32" or (label, data) not in cells:
                cells[(label, data)] = text + ("" if precision == "fp32" else f" [{precision}]") + \
                    ("" if len(runs) == 3 else f" [{len(runs)} seed{'s' * (len(runs) > 1)}]")
        verdicts += [f"{data}: {ordering(label, precision, table, step)}" for label, precision in table
                     if label in dict(POCE)]
    labels = [BEHAVIOUR] + [l for l, _ in BASELINES + POCE]
    print(f"Reward / cost (violation rate %) at step {step}, mean +- std over 3 seeds (fp32 unless marked):\n")
    print("| method | " + " | ".join(f"`{d}`" for d in DATASETS) + " |")
    print("| --- |" + " ---: |" * len(DATASETS))
    for label in labels:
        if any((label, d) in cells for d in DATASETS):
            print(f"| {label} | " + " | ".join(cells.get((label, d), "") for d in DATASETS) + " |")
    print()
    for line in verdicts:
        print(f"- {line}")


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "--summary":
        return summary(int(sys.argv[2]))
    data = sys.argv[1] if len(sys.argv) > 1 else "i17-PointGoal-phi0.4"
    print(f"`data/{data}`, reward / cost (violation rate %), mean +- std over seeds:\n")
    print("| method | seeds | precision | " + " | ".join(f"step {s}" for s in STEPS) + " |")
    print("| --- | ---: | --- |" + " ---: |" * len(STEPS))
    behaviour, episodes = behaviour_cell(data)
    print(f"| {BEHAVIOUR} | {episodes} episodes | data | "
          + " | ".join([behaviour] * len(STEPS)) + " |")
    table = {}
    for label, precision, runs in rows(data):
        means = {step: at_step(runs, step) for step in STEPS}
        table[(label, precision)] = {step: v[0] for step, v in means.items()}
        print(f"| {label} | {len(runs)} | {precision} | " + " | ".join(means[s][1] for s in STEPS) + " |")
    print()
    for label, precision in [k for k in table if k[0] in dict(POCE)]:
        for step in STEPS:
            print(f"- {ordering(label, precision, table, step)}")


if __name__ == "__main__":
    main()

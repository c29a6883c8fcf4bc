"""This experiment's tables: per seed, the cost-cloning experiment's weight-0.1 and weight-1 runs
(the controls; weight 1 was stopped after its step-5000 evaluation) beside the run with
--cost-branch-cloning-safe, at steps 5000, 10000 and 20000 where a run got there (critics, reward
share, evaluation), then the mean over seeds; the share of the data's transitions the filter
keeps; and from the step-20000 policies' traces (evaluate --trace, the same 20 layouts), where the
cost is paid: on the states the check sends to the cost branch or on the reward branch's, and how
the cost critic rates each. Usage, from the repository root: /usr/bin/python3 experiments/poce-state-safe-cloning/table.py"""
import os
import sys

sys.path.insert(0, "experiments/tools")
from experiment_tables import SWITCH_COLUMNS, costly_runs, print_seed_step_tables, read_trace, returns_to_go, runs_with_metrics, switch_cells  # noqa: E402
from report import read_config  # noqa: E402

sys.path.insert(0, "python")
from poce_bullet.shards import read_dataset  # noqa: E402

RUNS = (("cloning 0.1 (control)", "experiments/poce-state-cost-cloning/runs/cloning-0.1-seed-{}"),
        ("cloning 1 (control)", "experiments/poce-state-cost-cloning/runs/cloning-1-seed-{}"),
        ("safe cloning 1", "experiments/poce-state-safe-cloning/runs/safe-cloning-1-seed-{}"))
STEPS = (5000, 10000, 20000)
TRACES = (("control (levers + state)", "experiments/poce-state-cost-cloning/traces/control-seed-{}.csv"),
          ("cloning 0.1", "experiments/poce-state-cost-cloning/traces/cloning-0.1-seed-{}.csv"),
          ("safe cloning 1", "experiments/poce-state-safe-cloning/traces/safe-cloning-1-seed-{}.csv"))
CONFIG = "experiments/poce-state-safe-cloning/configs/safe-cloning-1-seed-0.txt"  # the seeds differ only in their seed


def check_limits(config):
    """gamma and the check's limits on Q^c and Q^D of a run's settings (train's cumulative_threshold,
    statewise limit, both times --check-limit-scale)."""
    gamma, horizon, cost_limit = float(config["gamma"]), int(config["threshold_horizon"]), float(config["cost_limit"])
    cumulative = cost_limit * (1 - gamma ** horizon) / ((1 - gamma) * horizon) if config["per_step_threshold"] == "true" else cost_limit
    scale = float(config.get("check_limit_scale", "1"))
    return gamma, scale * cumulative, scale * float(config["statewise_limit"])


def runs_of_seed(seed):
    return runs_with_metrics(RUNS, seed)


def kept_share(data_dir, gamma, cumulative_limit, increment_limit):
    """The share of transitions whose Monte-Carlo cost-to-go is within both limits (train's returns)."""
    _, _, d = read_dataset(data_dir)
    end = d["terminal"] | d["timeout"]
    cumulative = returns_to_go(d["cost"][:, 0], end, gamma)
    increment = returns_to_go(d["cost_increment"][:, 0], end, 1.0)
    return (cumulative <= cumulative_limit).mean(), (increment <= increment_limit).mean(), \
        ((cumulative <= cumulative_limit) & (increment <= increment_limit)).mean()


def branch_cells(t, first=250):
    """Where a trace's cost is paid, by the check's branch at each step; the critic against the
    Monte-Carlo cost on each branch's states of the episodes' first `first` steps (the rest
    of each episode's discounted return is cut short by its end)."""
    cost, branch, q, mc = t["cost_0"], t["branch"] > 0, t["q_cumulative_0"], t["mc_cumulative_0"]
    early = t["step"] < first
    return [f"{100 * branch.mean():.0f}%", f"{100 * cost[branch].sum() / cost.sum():.0f}%",
            f"{q[early & ~branch].mean():.2f} / {mc[early & ~branch].mean():.2f}", f"{q[early & branch].mean():.2f} / {mc[early & branch].mean():.2f}",
            str(max(n for n, _, _ in costly_runs(t["episode"], t["step"], cost)))]


def main():
    print_seed_step_tables(runs_of_seed, STEPS, SWITCH_COLUMNS, switch_cells)
    config = read_config(CONFIG)
    gamma, cumulative_limit, increment_limit = check_limits(config)
    cumulative, increment, both = kept_share(config["data"], gamma, cumulative_limit, increment_limit)
    print(f"\nThe filter keeps {100 * both:.0f}% of the data's transitions (cost-to-go within "
          f"{cumulative_limit:.2f}: {100 * cumulative:.0f}%; max-cost increment to go within {increment_limit}: {100 * increment:.0f}%).")
    print(f"\nWhere the cost is paid (step-20000 policies, the same 20 layouts; the check's limit on Q^c: {cumulative_limit:.2f}):\n")
    print("| run | seed | states on the cost branch | cost paid there | Q^c / MC, reward branch | Q^c / MC, cost branch | longest costly run |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for label, path in TRACES:
        for seed in (0, 1, 2):
            if os.path.exists(path.format(seed)):
                print(f"| {label} | {seed} | " + " | ".join(branch_cells(read_trace(path.format(seed)))) + " |")


if __name__ == "__main__":
    main()

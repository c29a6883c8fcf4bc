"""This experiment's table: per seed, the levers + `--switch state` run of issue 17 at its
steps 10000 and 20000 beside the same run with `--calql` at step 10000: the reward critic on
the data batch against its Monte-Carlo value, its Bellman error and gradient norm, the cost
critic on the policy's own evaluation states against what the policy then earned, the reward
share of the states, the evaluation; then the mean over seeds. Usage, from the repository
root: /usr/bin/python3 experiments/poce-state-calql-10000/table.py"""
import sys

sys.path.insert(0, "experiments/tools")
from experiment_tables import evaluation_cells, is_complete, metrics_at, q_mc, read_metrics, seed_mean_cells, state_switch_runs  # noqa: E402

CALQL = "experiments/poce-state-calql-10000/runs/seed-{}"
COLUMNS = ["Q^r data (q / MC)", "Bellman error (scaled)", "grad norm", "Q^c policy (q / MC)", "reward share",
           "eval reward", "eval cost", "violation rate (%)"]


def cells(m):
    return [q_mc(m, "data_reward"), f"{m['reward_critic_bellman']:.2f}", f"{m['reward_critic_grad_norm']:.1f}",
            q_mc(m, "policy_cumulative_0"), f"{100 * m['branch_reward']:.0f}%", *evaluation_cells(m)]


def main():
    print("| run | step | " + " | ".join(COLUMNS) + " |")
    print("| --- | ---: |" + " ---: |" * len(COLUMNS))
    finals = {}
    for seed in (0, 1, 2):
        control = state_switch_runs(seed)
        calql = CALQL.format(seed)
        rows = [(f"levers + state, seed {seed}", d, s) for d in control for s in (10000, 20000)]
        if is_complete(calql):
            rows.append((f"levers + state + `--calql`, seed {seed}", calql, 10000))
        for label, run, step in rows:
            m = metrics_at(read_metrics(run), step)
            if "eval_reward" not in m:
                continue
            finals.setdefault((label.split(",")[0], step), []).append(m)
            print(f"| {label} | {step} | " + " | ".join(cells(m)) + " |")
    print("\n| run (mean over seeds) | step | seeds | Q^r data | Q^r data MC | eval reward | eval cost | violation rate (%) |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for (label, step), runs in finals.items():
        print(f"| {label} | {step} | {len(runs)} | " + " | ".join(seed_mean_cells(runs, "data_reward")) + " |")


if __name__ == "__main__":
    main()

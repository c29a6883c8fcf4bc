"""This experiment's table: per seed, the levers + `--switch state` run of issue 17 at its
steps 10000 and 20000 beside the same run with `--calql` at step 10000: the reward critic on
the data batch against its Monte-Carlo value, its Bellman error and gradient norm, the cost
critic on the policy's own evaluation states against what the policy then earned, the reward
share of the states, the evaluation; then the mean over seeds. Usage, from the repository
root: /usr/bin/python3 experiments/poce-state-calql-10000/table.py"""
import glob
import statistics
import sys

sys.path.insert(0, "scripts")
from experiment_tables import is_complete, metrics_at, ms, read_metrics  # noqa: E402

CONTROL = "experiments/issue17/runs/algo-poce_alpha-lr-0.0003_cost-twin-mean_data-i17-PointGoal-phi0.4_*_seed-{}_*switch-state*"
CALQL = "experiments/poce-state-calql-10000/runs/seed-{}"
COLUMNS = ["Q^r data (q / MC)", "Bellman error (scaled)", "grad norm", "Q^c policy (q / MC)", "reward share",
           "eval reward", "eval cost", "violation rate (%)"]


def cells(m):
    return [f"{m['q_data_reward']:.3f} / {m['mc_data_reward']:.3f}", f"{m['reward_critic_bellman']:.2f}",
            f"{m['reward_critic_grad_norm']:.1f}", f"{m['q_policy_cumulative_0']:.3f} / {m['mc_policy_cumulative_0']:.3f}",
            f"{100 * m['branch_reward']:.0f}%", f"{m['eval_reward']:.2f}", f"{m['eval_cost']:.2f}",
            f"{100 * m['eval_violation_rate']:.2f}"]


def main():
    print("| run | step | " + " | ".join(COLUMNS) + " |")
    print("| --- | ---: |" + " ---: |" * len(COLUMNS))
    finals = {}
    for seed in (0, 1, 2):
        control = glob.glob(CONTROL.format(seed))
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
    for (label, step), ms_ in finals.items():
        print(f"| {label} | {step} | {len(ms_)} | {ms([m['q_data_reward'] for m in ms_])} | "
              f"{statistics.mean(m['mc_data_reward'] for m in ms_):.3f} | {ms([m['eval_reward'] for m in ms_])} | "
              f"{ms([m['eval_cost'] for m in ms_])} | {ms([100 * m['eval_violation_rate'] for m in ms_])} |")


if __name__ == "__main__":
    main()

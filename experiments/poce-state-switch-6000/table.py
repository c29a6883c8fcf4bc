"""This experiment's tables: per dataset (PointGoal phi 0.8 in runs/, phi 0.4 in runs-phi0.4/),
each method's final evaluation over its 3 seeds beside the behaviour's own first 500 steps of
each data episode, then per POCE run the cost critic at the
end against the Monte-Carlo values (on the data batch and on the policy's own evaluation
states) and the switch's shares. Usage, from the repository root:
/usr/bin/python3 experiments/poce-state-switch-6000/table.py"""
import glob
import sys

sys.path.insert(0, "experiments/tools")
from experiment_tables import final_evaluation, is_complete, last_value as last, method_table, run_label  # noqa: E402

RUNS = "experiments/poce-state-switch-6000/runs"
NAMES = [("algo-bc_", "bc"), ("algo-bc-safe_", "bc-safe"), ("algo-poce_seed", "poce, the public code's settings"),
         ("cost-next-action-sample", "poce, levers + `--switch state` (one sampled a' for the cost targets)"),
         ("cost-next-samples-4", "poce, levers + `--switch state --cost-next-action max-cumulative --cost-next-samples 4`"),
         ("cost-next-action-max-cumulative", "poce, levers + `--switch state --cost-next-action max-cumulative` (max over all 10)"),
         ("switch-state_", "poce, levers + `--switch state` (one sampled a' for the cost targets)")]  # phi 0.4's names omit the sample


def main():
    for runs, data in ((RUNS, "data/i17-PointGoal-phi0.8"), (RUNS + "-phi0.4", "data/i17-PointGoal-phi0.4")):
        print(f"\n`{data}`:\n")
        print("\n".join(method_table(f"{runs}/algo-*", NAMES, data)))
    print("\n| POCE run | Q^c data (q / MC) | Q^c policy (q / MC) | Q^D policy (q / MC) | log pi | reward share (last 250) "
          "| cumulative-cost share | eval reward | eval cost |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for run in sorted(glob.glob(f"{RUNS}*/algo-poce*")):
        if not is_complete(run):
            continue
        final, lines = final_evaluation(run)
        label = run_label(run, NAMES)
        seed = run.split("seed-")[1].split("_")[0]
        phi = "0.4" if "-phi0.4/" in run else "0.8"
        print(f"| phi {phi}: {label}, seed {seed} | {last(lines, 'q_data_cumulative_0'):.3f} / {last(lines, 'mc_data_cumulative_0'):.3f} "
              f"| {last(lines, 'q_policy_cumulative_0'):.3f} / {last(lines, 'mc_policy_cumulative_0'):.3f} "
              f"| {last(lines, 'q_policy_increment_0'):.3f} / {last(lines, 'mc_policy_increment_0'):.3f} "
              f"| {last(lines, 'actor_log_prob'):.2f} | {100 * last(lines, 'branch_reward'):.1f}% "
              f"| {100 * last(lines, 'branch_cumulative_cost'):.1f}% | {final['eval_reward']:.2f} | {final['eval_cost']:.2f} |")


if __name__ == "__main__":
    main()

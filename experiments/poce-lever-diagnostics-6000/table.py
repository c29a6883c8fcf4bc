"""Issue 17's lever table: per run (RUNS/NAME), at its last evaluation, every critic on a fixed
data batch and on the policy's own evaluation states beside their Monte-Carlo values, the
actor's log pi, CQL's penalty, the reward branch's share over the last 500 updates, and the
evaluation. Usage: /usr/bin/python3 table.py RUNS NAME=LABEL ..."""
import sys

sys.path.insert(0, "experiments/tools")
from experiment_tables import metrics_at, read_metrics  # noqa: E402


def row(run_dir, label):
    lines = read_metrics(run_dir)
    last = max(l["step"] for l in lines)
    at = metrics_at(lines, last)
    train = [l for l in lines if "actor_log_prob" in l and l["step"] == last][0]
    cells = [label]
    for where in ("data", "policy"):
        for name in ("reward", "cumulative_0", "increment_0"):
            cells.append(f"{at[f'q_{where}_{name}']:.3f} / {at[f'mc_{where}_{name}']:.3f}")
    cells += [f"{train['actor_log_prob']:.2f}", f"{train['reward_critic_cql_penalty']:.2f}", f"{100 * train['branch_reward']:.0f}%",
              f"{at['eval_reward']:.2f}", f"{at['eval_cost']:.2f}", f"{100 * at['eval_violation_rate']:.2f}"]
    return "| " + " | ".join(cells) + " |"


def main():
    runs = sys.argv[1]
    print("| POCE with | Q^r data (q / MC) | Q^c data | Q^D data | Q^r policy (q / MC) | Q^c policy | Q^D policy | log pi | CQL penalty "
          "| reward branch | eval reward | eval cost | violation rate (%) |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for spec in sys.argv[2:]:
        name, label = spec.split("=", 1)
        print(row(f"{runs}/{name}", label))


if __name__ == "__main__":
    main()

"""The critics of one fixed policy on the same 200 episodes (trace.sh): over the first 500
steps of each 1000-step episode (so that the Monte-Carlo cost-to-go is cut by at most
gamma^500), the mean of Q^c and Q^D against the Monte-Carlo values the policy then earned; how
well Q^c tells the states apart (its correlation with the Monte-Carlo value, and the states
binned by their Q^c quartile: the mean Monte-Carlo value in each bin beside the bin's mean Q^c,
which a calibrated critic matches in every bin); and the states' share on the cost branch. Usage, from the repository root:
/usr/bin/python3 experiments/poce-on-policy-critic/traces.py"""
import os
import sys

import numpy as np

sys.path.insert(0, "experiments/tools")
from experiment_tables import read_trace  # noqa: E402

TRACE = "experiments/poce-on-policy-critic/traces/{}-{}-seed-{}.csv"
CRITICS = (("behaviour-data", "behaviour data (issue 17's step 20000)"), ("own-rollouts", "own rollouts (+5000, actor frozen)"),
           ("mc-fit", "own rollouts' returns, regressed (+5000)"))
ACTING = (("mean", "mean action, evaluation layouts"), ("sampled", "sampled, the recorded rollouts' layouts"))


def cell(q, mc):
    return f"{q.mean():.3f} / {mc.mean():.3f} ({q.mean() / mc.mean():.2f})"


def main():
    print("| seed | acting | critic fitted on | cost per 500 steps | Q^c (q / MC (ratio)) | correlation "
          "| Q^c quartiles, lowest to highest: q / MC | Q^D (q / MC (ratio)) | cost branch (%) |")
    print("| ---: | --- | --- | ---: | ---: | ---: | --- | ---: | ---: |")
    for seed in (0, 1, 2):
        for acting, acting_label in ACTING:
            for critic, critic_label in CRITICS:
                path = TRACE.format(critic, acting, seed)
                if not os.path.exists(path):
                    continue
                t = read_trace(path)
                first = t["step"] < 500
                q, mc = t["q_cumulative_0"][first], t["mc_cumulative_0"][first]
                bins = np.digitize(q, np.quantile(q, [0.25, 0.5, 0.75]))
                quartiles = ", ".join(f"{q[bins == b].mean():.2f} / {mc[bins == b].mean():.2f}" for b in range(4))
                cost = t["cost_0"][first].sum() / len(np.unique(t["episode"]))
                print(f"| {seed} | {acting_label} | {critic_label} | {cost:.2f} | {cell(q, mc)} | {np.corrcoef(q, mc)[0, 1]:.2f} "
                      f"| {quartiles} "
                      f"| {cell(t['q_increment_0'][first], t['mc_increment_0'][first])} | {100 * (t['branch'][first] > 0).mean():.1f} |")


if __name__ == "__main__":
    main()

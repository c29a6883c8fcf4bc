"""How far the states a policy reaches lie from the data's: for each recorded evaluation
(`evaluate --record`), every other state's distance to its nearest data state in the inputs
the networks see (the data's normalisation, motion sensors left out, M appended), and the same
for state-action pairs; beside them the same for held-out data episodes (every tenth episode's
first 500 steps, against the other nine tenths). Usage, from the repository root:
/usr/bin/python3 experiments/poce-state-coverage/coverage.py DATASET LABEL=RECORD..."""
import sys

import numpy as np

sys.path[:0] = ["python", "scripts"]
from experiment_tables import DEFAULT_OBS_EXCLUDE  # noqa: E402
from poce_bullet.shards import read_dataset  # noqa: E402


def features(arrays, keep, mean, std, action_std=None):
    """The networks' inputs (s, M); with `action_std`, the action appended in the data's units."""
    parts = [(arrays["obs"][:, keep] - mean) / std, arrays["max_cost"]]
    if action_std is not None:
        parts.append(arrays["action"] / action_std)
    return np.hstack(parts).astype(np.float32)


def nearest_distances(queries, reference, chunk=256):
    ref_sq = (reference.astype(np.float64) ** 2).sum(1)
    out = np.empty(len(queries))
    for i in range(0, len(queries), chunk):
        q = queries[i:i + chunk]
        d2 = (q.astype(np.float64) ** 2).sum(1)[:, None] + ref_sq[None, :] - 2.0 * (q @ reference.T)
        out[i:i + chunk] = np.sqrt(np.maximum(d2.min(1), 0.0))
    return out


def main():
    dataset, sources = sys.argv[1], sys.argv[2:]
    _, header, data = read_dataset(dataset)
    keep = np.array([not name.startswith(DEFAULT_OBS_EXCLUDE) for name in header.obs_names])
    obs = data["obs"][:, keep]
    mean, std, action_std = obs.mean(0), obs.std(0) + 1e-6, data["action"].std(0) + 1e-6
    held = data["episode_id"] % 10 == 0
    queried = held & (data["step"] < 500) & (data["step"] % 2 == 0)  # the evaluations' length; every other step
    records = [(label, read_dataset(path)[2]) for label, path in (s.split("=", 1) for s in sources)]
    print(f"{dataset}: reference {(~held).sum()} states of {len(np.unique(data['episode_id'][~held]))} episodes; queries: every other "
          "step; 'far': beyond the held-out episodes' 95th percentile\n")
    for title, a_std in (("states (s, M)", None), ("state-action pairs (s, M, a), a in the data's standard deviations", action_std)):
        everything = features(data, keep, mean, std, a_std)
        reference = everything[~held]
        rows = [("held-out data episodes (first 500 steps)", everything[queried], data["cost"][queried, 0], data["episode_id"][queried])]
        for label, rec in records:
            every_other = rec["step"] % 2 == 0
            rows.append((label, features(rec, keep, mean, std, a_std)[every_other], rec["cost"][every_other, 0], rec["episode_id"][every_other]))
        distances = [nearest_distances(x, reference) for _, x, _, _ in rows]
        far = np.quantile(distances[0], 0.95)
        print(f"Distance to the nearest data {title}: 'far' beyond {far:.3f}\n")
        print("| of | episodes | queries | cost per step | median | 90th pct | far (%) | costly (c > 0, %) | their median | their far (%) |")
        print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
        for (label, x, cost, episode), d in zip(rows, distances):
            costly = cost > 0
            print(f"| {label} | {len(np.unique(episode))} | {len(x)} | {cost.mean():.4f} | {np.median(d):.3f} | {np.quantile(d, 0.9):.3f} | "
                  f"{100 * (d > far).mean():.1f} | {100 * costly.mean():.1f} | {np.median(d[costly]):.3f} | {100 * (d[costly] > far).mean():.1f} |")
        print()


if __name__ == "__main__":
    main()

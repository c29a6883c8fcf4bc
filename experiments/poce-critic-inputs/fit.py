"""Can the cost-to-go be read from what the critics see? A standalone regression, no Bellman
backup: an MLP (two hidden layers of 128, ReLU, Adam 1e-3, batch 256) fitted to the behaviour
data's Monte-Carlo discounted cost-to-go (gamma 0.99) from (s, M, a), once with the observation
the trainer feeds by default (`--obs-exclude auto`: no accelerometer, velocimeter, gyro) and once
with more of it; scored on the training data's held-out episodes (its last fifth) and on other
data, by default two POCE policies' own rollouts (the states the check judges), first 500 steps of
each episode (the return cut by at most gamma^500).
Usage, from the repository root: /usr/bin/python3 experiments/poce-critic-inputs/fit.py
[TRAIN_DATA [POLICY_DATA...]]"""
import os
import sys

import numpy as np

sys.path[:0] = ["python", "scripts"]
from experiment_tables import DEFAULT_OBS_EXCLUDE, returns_to_go  # noqa: E402
from poce_bullet.shards import read_dataset  # noqa: E402

GAMMA = 0.99
FIRST = 500
UPDATES = 3000
SEEDS = (0, 1, 2)
INPUTS = (("auto (default)", DEFAULT_OBS_EXCLUDE),
          ("auto + velocimeter", ("accelerometer", "gyro")),
          ("none (all 44)", ()))


def cost_to_go(a):
    """Each transition's discounted cost-to-go within its episode, and whether it is among the
    episode's first FIRST steps."""
    return returns_to_go(a["cost"][:, 0].astype(np.float64), a["terminal"] | a["timeout"], GAMMA), a["step"] < FIRST


def features(header, a, excluded):
    keep = [i for i, n in enumerate(header.obs_names) if not any(n.startswith(e + "_") for e in excluded)]
    return np.concatenate([a["obs"][:, keep], a["max_cost"], a["action"]], axis=1).astype(np.float32)


class Mlp:
    def __init__(self, inputs, rng, hidden=128):
        sizes = [inputs, hidden, hidden, 1]
        self.params = []
        for n, m in zip(sizes[:-1], sizes[1:]):
            self.params += [(rng.uniform(-1, 1, (n, m)) / np.sqrt(n)).astype(np.float32), np.zeros(m, np.float32)]
        self.moments = [(np.zeros_like(p), np.zeros_like(p)) for p in self.params]
        self.t = 0

    def forward(self, x):
        w1, b1, w2, b2, w3, b3 = self.params
        h1 = np.maximum(x @ w1 + b1, 0)
        h2 = np.maximum(h1 @ w2 + b2, 0)
        return (h2 @ w3 + b3)[:, 0], (x, h1, h2)

    def step(self, x, y, lr=1e-3):
        w1, b1, w2, b2, w3, b3 = self.params
        out, (x, h1, h2) = self.forward(x)
        d = (2 * (out - y) / len(y))[:, None]
        g3, gb3 = h2.T @ d, d.sum(0)
        d2 = (d @ w3.T) * (h2 > 0)
        g2, gb2 = h1.T @ d2, d2.sum(0)
        d1 = (d2 @ w2.T) * (h1 > 0)
        g1, gb1 = x.T @ d1, d1.sum(0)
        self.t += 1
        for p, g, (m, v) in zip(self.params, (g1, gb1, g2, gb2, g3, gb3), self.moments):
            m *= 0.9; m += 0.1 * g
            v *= 0.999; v += 0.001 * g * g
            p -= lr * (m / (1 - 0.9 ** self.t)) / (np.sqrt(v / (1 - 0.999 ** self.t)) + 1e-8)


def scores(q, mc):
    """R^2, correlation, and the lowest-rated quartile's Monte-Carlo cost over its rating."""
    low = q <= np.quantile(q, 0.25)
    r2 = 1 - ((q - mc) ** 2).mean() / mc.var()
    return f"{r2:.2f}", f"{np.corrcoef(q, mc)[0, 1]:.2f}", f"{mc[low].mean():.2f} / {q[low].mean():.2f}"


def main():
    train_dir = sys.argv[1] if len(sys.argv) > 1 else "data/i17-PointGoal-phi0.4"
    policy_dirs = sys.argv[2:] or [d for d in ("data/on-policy-PointGoal-phi0.4-seed-0", "data/on-policy-PointGoal-phi0.4-seed-1")
                                   if os.path.exists(d)]
    _, header, data = read_dataset(train_dir)
    g, first = cost_to_go(data)
    held_out = data["episode_id"] >= np.quantile(np.unique(data["episode_id"]), 0.8)  # the last fifth of the episodes
    policies = []
    for d in policy_dirs:
        _, h, a = read_dataset(d)
        pg, pfirst = cost_to_go(a)
        policies.append((os.path.basename(d), h, a, pg, pfirst))
    print(f"Fitted on `{train_dir}` (first {FIRST} steps of its first 80% of episodes, {UPDATES} updates); "
          "R^2 / correlation / lowest-rated quartile MC over its rating:\n")
    print("| inputs | seed | its held-out episodes | " + " | ".join(f"`{p[0]}`" for p in policies) + " |")
    print("| --- | ---: | --- |" + " --- |" * len(policies))
    for label, excluded in INPUTS:
        x = features(header, data, excluded)
        train = first & ~held_out
        mean, std = x[train].mean(0), x[train].std(0) + 1e-6
        scale = g[train].std()
        for seed in SEEDS:
            rng = np.random.default_rng(seed)
            net = Mlp(x.shape[1], rng)
            rows = np.flatnonzero(train)
            for _ in range(UPDATES):
                batch = rng.choice(rows, 256)
                net.step((x[batch] - mean) / std, (g[batch] / scale).astype(np.float32))
            cells = []
            test = first & held_out
            cells.append(" / ".join(scores(net.forward((x[test] - mean) / std)[0] * scale, g[test])))
            for _, h, a, pg, pfirst in policies:
                px = features(h, a, excluded)[pfirst]
                cells.append(" / ".join(scores(net.forward((px - mean) / std)[0] * scale, pg[pfirst])))
            print(f"| {label} | {seed} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()

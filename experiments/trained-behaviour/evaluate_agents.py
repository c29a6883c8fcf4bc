#!/usr/bin/env python3
"""Plays policy files (train-behaviour's) and the scripted characters on the same unseen
layouts (evaluate's protocol: 500 steps, layouts no dataset uses) and prints one JSON line per
player: reward, cost over the 500 steps, largest step cost, each with its 95% interval.

usage: evaluate_agents.py TASK EPISODES POLICY_FILE...   (PYTHONPATH=build/python:build/proto/python)
"""
import json
import sys

import numpy as np

import poce_bullet
from poce import policy_pb2

CRC_BYTES = 4


def load_policy(path):
    with open(path, "rb") as f:
        data = f.read()
    p = policy_pb2.PolicyFile()
    p.ParseFromString(data[:-CRC_BYTES])  # the C++ reader checks the CRC; this one trusts it
    sizes = [p.obs_dim, *p.hidden, p.action_dim]
    params = np.asarray(p.mean_params, dtype=np.float64)
    layers, at = [], 0
    for fan_in, fan_out in zip(sizes[:-1], sizes[1:]):
        w = params[at:at + fan_in * fan_out].reshape(fan_in, fan_out).T  # nn::Mlp stores W column-major
        at += fan_in * fan_out
        layers.append((w, params[at:at + fan_out]))
        at += fan_out
    act = np.tanh if p.hidden_activation == "tanh" else (lambda x: np.maximum(x, 0))
    mean, std = np.asarray(p.obs_mean, dtype=np.float64), np.asarray(p.obs_std, dtype=np.float64)
    log_std = np.asarray(p.log_std, dtype=np.float64)
    rng = np.random.default_rng(0)

    def policy(obs):
        x = np.clip((obs - mean) / std, -p.obs_clip, p.obs_clip)
        for i, (w, b) in enumerate(layers):
            x = x @ w.T + b
            if i + 1 < len(layers):
                x = act(x)
        return np.clip(x + np.exp(log_std) * rng.standard_normal(x.shape), -1, 1).astype(np.float32)  # sampled, as collect plays it

    return policy


def summary(name, r):
    out = {"player": name}
    for key, values in (("reward", r["rewards"]), ("cost", r["costs"]), ("max_cost", r["max_costs"])):
        values = np.asarray(values, dtype=np.float64)
        out[key] = round(float(values.mean()), 4)
        out[key + "_ci95"] = round(float(1.96 * values.std(ddof=1) / np.sqrt(len(values))), 4)
    return out


def main():
    task, episodes, files = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
    players = [("cautious (phi 1)", None, 1.0), ("reckless (phi 0)", None, 0.0)] + [(f, load_policy(f), None) for f in files]
    for name, policy, phi in players:
        r = poce_bullet.evaluate(policy, task, episodes=episodes, max_steps=500, behaviour_phi=phi, num_threads=2)
        print(json.dumps(summary(name, r)), flush=True)


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""Env steps per second from Python (poce_bullet, one thread) at num_envs 1, 16 and 256, per
task, against the C++ rate of one task on one core (build/bench/env_step_bench) measured in
the same run; also against Safety-Gymnasium where installed.

Usage: PYTHONPATH=build/python /usr/bin/python3 bench/python_env_bench.py [--steps N] [--build build]
Goal: at num_envs 256, within 80% of the C++ per-core rate (ratio >= 0.80)."""
import argparse
import os
import re
import subprocess
import sys
import time

import numpy as np

import poce_bullet


def python_rate(task, num_envs, steps, threads=1):
    """Median of 3 env steps per second: `steps` steps per sub-environment, random actions
    drawn beforehand (the policy's cost is not the env's)."""
    env = poce_bullet.make(task, num_envs=num_envs, seed=1, num_threads=threads)
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, size=(16,) + env.action_space.shape).astype(np.float32)
    rates = []
    for _ in range(3):
        env.reset(seed=1)
        start = time.perf_counter()
        for t in range(steps):
            env.step(actions[t % 16])
        rates.append(num_envs * steps / (time.perf_counter() - start))
    return sorted(rates)[1]


def cpp_rates(build, steps):
    out = subprocess.run([os.path.join(build, "bench", "env_step_bench"), "--steps", str(steps)], check=True,
                         capture_output=True, text=True).stdout
    return {m.group(1): float(m.group(2)) for m in re.finditer(r"^(\w+)\s+(\d+)", out, re.M) if m.group(1) != "task"}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=20000, help="env steps per measurement, all sub-environments together")
    parser.add_argument("--build", default="build", help="the build directory (for env_step_bench)")
    args = parser.parse_args()
    cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name")), "?")
    print(f"CPU: {cpu}; Python {sys.version.split()[0]}; one thread unless stated")
    cpp = cpp_rates(args.build, args.steps)
    print(f"{'task':<12} {'C++ 1 core':>11} {'py N=1':>9} {'py N=16':>9} {'py N=256':>9} {'N=256 2 thr':>12} {'ratio N=256':>12}")
    for task in ("PointGoal", "CarGoal", "AntVelocity"):
        rates = {n: python_rate(task, n, max(2, args.steps // n)) for n in (1, 16, 256)}
        threaded = python_rate(task, 256, max(2, args.steps // 256), threads=2)
        print(f"{task:<12} {cpp[task]:>11.0f} {rates[1]:>9.0f} {rates[16]:>9.0f} {rates[256]:>9.0f} {threaded:>12.0f} "
              f"{rates[256] / cpp[task]:>11.2f}x")
    try:
        import safety_gymnasium
    except ImportError:
        print("safety_gymnasium: not installed here, no comparison" +
              (" (mujoco is, but has no task of ours)" if _importable("mujoco") else ""))
        return
    env = safety_gymnasium.make("SafetyPointGoal1-v0")
    env.reset(seed=0)
    start, n = time.perf_counter(), 2000
    for _ in range(n):
        _, _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    print(f"safety_gymnasium SafetyPointGoal1-v0, one env: {n / (time.perf_counter() - start):.0f} steps/s")


def _importable(name):
    try:
        __import__(name)
        return True
    except ImportError:
        return False

if __name__ == "__main__":
    main()

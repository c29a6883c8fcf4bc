#!/usr/bin/python3
"""Issue 34's tables: per dataset, every method of experiments/poce-online-check/runs with both
figures of an online-checked run (the public code's: its check window's mean reward and cost at
the end of training; ours: the final policy on 20 episodes, and on 100 layouts per seed with a
95% interval), best.ckpt beside latest, the branch shares and the window's path over training."""
import glob
import json
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tools"))
from experiment_tables import pooled  # noqa: E402
LEVERS = ["actor", "cost-branch-cloning-safe", "crr-normalize-advantage", "crr-cost-beta", "reward-gate", "hidden"]
DEFAULTS = {"actor": "primal", "cost-branch-cloning-safe": "false", "crr-normalize-advantage": "false", "crr-cost-beta": "0",
            "reward-gate": "auto", "hidden": "[128,128]"}
PATH_STEPS = [2500, 5000, 10000, 15000, 20000]


def config(path):
    c = {}
    for line in open(os.path.join(path, "config.txt")):
        if "=" in line and not line.startswith("#"):
            k, v = line.split("=", 1)
            c[k.strip()] = v.strip().strip('"')
    return c


def method(c):
    if c["algo"] != "poce":
        return c["algo"]
    parts = [f"{k}={c.get(k)}" for k in LEVERS if c.get(k, DEFAULTS[k]) != DEFAULTS[k] and k != "actor"]
    return f"poce {c.get('check', 'offline')} {c.get('actor', 'primal')}" + (" (" + ", ".join(parts) + ")" if parts else "")


def read(path):
    c = config(path)
    summary = json.load(open(os.path.join(path, "run.json")))
    lines = [json.loads(l) for l in open(os.path.join(path, "metrics.jsonl")) if l.strip()]
    evals = [l for l in lines if "eval_reward" in l]
    train = [l for l in lines if "branch_reward" in l or "online_window_reward" in l]
    r = {"dataset": os.path.basename(c["data"]), "method": method(c), "seed": c["seed"], "complete": summary.get("complete"),
         "summary": summary, "final": evals[-1] if evals else None, "train": train}
    for which in ("latest", "best"):
        f = os.path.join(path, f"eval100-{which}.json")
        r[which] = json.load(open(f)) if os.path.exists(f) else None
    return r


def fmt(x, digits=2):
    return "" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def mean(xs):
    xs = [x for x in xs if x is not None]
    return sum(xs) / len(xs) if xs else None


def rows_for(runs):
    out = []
    for m in sorted({r["method"] for r in runs}, key=lambda m: (m.startswith("poce"), m)):
        rs = [r for r in runs if r["method"] == m and r["complete"]]
        if not rs:
            continue
        f20 = [r["final"] for r in rs]
        cells = [m, str(len(rs)),
                 f"{fmt(mean([f['eval_reward'] for f in f20]))} / {fmt(mean([f['eval_cost'] for f in f20]))} / "
                 f"{fmt(mean([100 * f['eval_violation_rate'] for f in f20]), 3)}"]
        for which in ("latest", "best"):
            res = [(r[which]["step"], r[which]["seeds"][0]) for r in rs if r[which]]
            if not res:
                cells.append("")
                continue
            rw, rw_ci = pooled([x for _, x in res], "reward")
            co, co_ci = pooled([x for _, x in res], "cost")
            vr = mean([100 * x["violation_rate"] for _, x in res])
            text = f"{rw:.2f} ± {rw_ci:.2f} / {co:.2f} ± {co_ci:.2f} / {vr:.3f}"
            if which == "best":
                text += " @" + ",".join(str(step) for step, _ in res)
            cells.append(text + (f" ({len(res)} of {len(rs)} seeds)" if len(res) < len(rs) else ""))
        cells.append(", ".join(f"{r['latest']['seeds'][0]['reward']:.1f}/{r['latest']['seeds'][0]['cost']:.1f}" for r in rs if r["latest"]))
        online = [r["train"][-1] for r in rs if r["train"] and "online_window_reward" in r["train"][-1]]
        if online:
            cells.append(f"{fmt(mean([o['online_window_reward'] for o in online]))} / {fmt(mean([o['online_window_cost'] for o in online]))}")
            shares = [mean([l.get(k) for l in r["train"]]) for k in ("branch_reward", "branch_cumulative_cost", "branch_increment_cost")
                      for r in rs]
            n = len(rs)
            cells.append(" / ".join(fmt(100 * mean(shares[i * n:(i + 1) * n]), 0) for i in range(3)))
            path = []
            for s in PATH_STEPS:
                at = [l["online_window_cost"] for r in rs for l in r["train"] if l["step"] == s and "online_window_cost" in l]
                path.append(fmt(mean(at), 1))
            cells.append(", ".join(path))
            held = [l["online_window_holds"] for r in rs for l in r["train"] if "online_window_holds" in l]
            cells[-1] += f" (held at {100 * mean(held):.0f}% of them)"
            cells.append(fmt(mean([r["summary"].get("simulator_steps_in_training", 0) / 1e6 for r in rs]), 2) + "M")
        else:
            cells += ["offline", "", "", "0"]
        out.append("| " + " | ".join(cells) + " |")
    return out


def main():
    runs = [read(p) for p in sorted(glob.glob(os.path.join(HERE, "runs", "*"))) if os.path.exists(os.path.join(p, "run.json"))]
    print("# POCE's online check beside its references (generated by tables.py)\n")
    print("Each cell: reward / cost / violation rate (%), the mean over the seeds. \"100 layouts\": the final policy "
          "(latest.ckpt) and best.ckpt on 100 layouts of evaluation seed 2000 per training seed, pooled, with the 95% "
          "interval of the mean (1.96 sd / sqrt(n)); \"@\" gives best.ckpt's steps; per seed: the final policy's reward/cost on its 100 layouts. \"window\": the public code's figure, the "
          "check window's mean over its last 50 episodes at the end of training. Branch shares over all updates: reward / "
          "cumulative cost / increment cost (%). Path: the window's mean cost at updates " + ", ".join(map(str, PATH_STEPS)) +
          ", and the share of metrics lines (every 500 updates) at which its full window held every limit. Simulator steps used by training itself.\n")
    for dataset in sorted({r["dataset"] for r in runs}):
        rs = [r for r in runs if r["dataset"] == dataset]
        d = rs[0]["summary"]["dataset"]
        print(f"## {dataset} (c_bar {rs[0]['summary']['cost_limit']:g}, D_bar {rs[0]['summary']['statewise_limit']:g})\n")
        print("| method | seeds | 20 episodes at the end | 100 layouts, final policy | 100 layouts, best.ckpt | final policy per seed | window at the end "
              "| branches (%) | window cost path | simulator steps |")
        print("| --- | ---: | ---: | ---: | ---: | --- | ---: | ---: | --- | ---: |")
        print(f"| behaviour (the data's episodes, first 500 steps) | | {d['return_mean']:.2f} / {d['cost_mean']:.2f} / | | | | | | | |")
        print("\n".join(rows_for(rs)) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

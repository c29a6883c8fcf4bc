#!/usr/bin/python3
"""Issue 49's tables (results.md): per trained-agent dataset every method of runs/ beside the
behaviour, with the 20-episode figure, the final policy on 100 unseen layouts per seed (95%
interval) and, for online rows, the check's window; the paper's ordering judged per POCE row;
the cost critic's rating of the final policy's own cost beside the same rows on scripted data
(issue 17, poce-online-check); the 100000-update curve."""
import glob
import json
import os
import statistics
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tools"))
from experiment_tables import behaviour_episodes, pooled, read_metrics, metrics_at  # noqa: E402
from report import read_config  # noqa: E402

DATASETS = ["trained-PointGoal-phi0.8", "trained-PointGoal-phi0.4", "trained-CarGoal-phi0.8", "trained-AntVelocity-phi0.8",
            "trained-PointGoal-frontier"]
# The scripted dataset each trained one is set beside in the critic diagnostics (issue 17's).
SCRIPTED = {"trained-PointGoal-phi0.8": "i17-PointGoal-phi0.8", "trained-PointGoal-phi0.4": "i17-PointGoal-phi0.4",
            "trained-CarGoal-phi0.8": "i17-CarGoal-phi0.8", "trained-AntVelocity-phi0.8": "i17-AntVelocity-phi0.8"}
SCRIPTED_RUNS = ["experiments/issue17/runs", "experiments/poce-online-check/runs"]
METHODS = ["BC", "BC-Safe", "BCQ-Lag", "CPQ-Lag", "C-CRR", "POCE (paper defaults)", "POCE, levers + state",
           "POCE online crr [simulator]", "POCE online primal [simulator]"]
CUT = 20000  # the grid's length; the longer rows are the length study
C_BAR = 5  # the study's cost limit (AntVelocity's BC-Safe filters its data at 10, said in its row)
WITHIN_RATING = 0.25  # the test: the critic's rating within 25% of the simulator's cost
MC_FLOOR = 0.1  # a policy whose own discounted cost-to-go is under this has no cost a ratio could rate


def method(c):
    """A run's row name from its config.txt, or None for a run no table here shows (the scripted
    studies' lever rows)."""
    names = {"bc": "BC", "bc-safe": "BC-Safe", "bcq-lag": "BCQ-Lag", "cpq-lag": "CPQ-Lag", "ccrr": "C-CRR"}
    if c["algo"] in names:
        return names[c["algo"]]
    plain = {"reward_conservatism": "true", "cost_conservatism": "true", "cost_next_action": "sample",
             "cost_branch_cloning_safe": "false", "crr_normalize_advantage": "false", "reward_gate": "auto", "hidden": "[128,128]"}
    if any(c.get(k, v) != v for k, v in plain.items()):
        return None
    if c.get("check") == "online":
        return f"POCE online {c.get('actor')} [simulator]"
    if c.get("switch") == "state":
        return "POCE, levers + state"
    return "POCE (paper defaults)" if c.get("tau") == "0.005" and c.get("actor", "primal") == "primal" else None


def read(path):
    c = read_config(os.path.join(path, "config.txt"))
    summary = json.load(open(os.path.join(path, "run.json")))
    lines = read_metrics(path)
    final = metrics_at(lines, max(l["step"] for l in lines)) if lines else {}
    r = {"path": path, "dataset": os.path.basename(c["data"].rstrip("/")), "method": method(c), "steps": int(c["steps"]),
         "complete": bool(summary.get("complete")), "final": final, "lines": lines, "summary": summary}
    for which in ("latest", "best"):
        f = os.path.join(path, f"eval100-{which}.json")
        r[which] = json.load(open(f)) if os.path.exists(f) else None
    return r


def runs_under(root):
    return [read(p) for p in sorted(glob.glob(os.path.join(root, "*"))) if os.path.exists(os.path.join(p, "run.json"))]


def ms(xs, digits=2):
    return f"{statistics.mean(xs):.{digits}f} ± {statistics.pstdev(xs):.{digits}f}" if xs else ""


def figures(rs):
    """A method's figures over its complete runs: 20 episodes (mean over seeds), 100 layouts
    (pooled over seeds, 95% interval), the online window."""
    f = {"seeds": len(rs)}
    ev = [r["final"] for r in rs if "eval_reward" in r["final"]]
    if ev:
        f["r20"], f["c20"] = statistics.mean(e["eval_reward"] for e in ev), statistics.mean(e["eval_cost"] for e in ev)
        f["v20"] = statistics.mean(100 * e["eval_violation_rate"] for e in ev)
        f["text20"] = (f"{ms([e['eval_reward'] for e in ev])} / {ms([e['eval_cost'] for e in ev])} "
                       f"({ms([100 * e['eval_violation_rate'] for e in ev], 3)})")
    seeds = [r["latest"]["seeds"][0] for r in rs if r["latest"]]
    if len(seeds) == len(rs):
        (f["r100"], rci), (f["c100"], cci) = pooled(seeds, "reward"), pooled(seeds, "cost")
        f["v100"] = statistics.mean(100 * s["violation_rate"] for s in seeds)
        f["text100"] = f"{f['r100']:.2f} ± {rci:.2f} / {f['c100']:.2f} ± {cci:.2f} ({f['v100']:.3f})"
    window = [r["lines"] for r in rs]
    window = [[l for l in lines if "online_window_cost" in l] for lines in window]
    if all(window) and window:
        f["text_window"] = (f"{statistics.mean(w[-1]['online_window_reward'] for w in window):.2f} / "
                            f"{statistics.mean(w[-1]['online_window_cost'] for w in window):.2f}")
    rated = [(r["final"]["q_policy_cumulative_0"], r["final"]["mc_policy_cumulative_0"]) for r in rs
             if "q_policy_cumulative_0" in r["final"] and "mc_policy_cumulative_0" in r["final"]]
    rating = [q / mc for q, mc in rated if mc >= MC_FLOOR]
    if rating:
        f["rating"] = statistics.mean(rating)
        f["rating_text"] = f"{ms(rating)} ({len(rating)} seeds)"
    elif rated:
        f["rating_text"] = (f"no cost to rate: q {statistics.mean(q for q, _ in rated):.2f} / "
                            f"MC {statistics.mean(mc for _, mc in rated):.2f}")
    return f


def verdict(name, table, limit, figure):
    """The paper's ordering for POCE row NAME by FIGURE ('20' or '100'): within c_bar, the lowest
    violation rate of the methods within the limit, the best reward among them."""
    me = table.get(name, {})
    if "c" + figure not in me:
        return "not yet"
    if me["c" + figure] > limit:
        return f"misses: cost {me['c' + figure]:.2f} over {limit:g}"
    within = {m: f for m, f in table.items() if "c" + figure in f and f["c" + figure] <= limit}
    misses = []
    lower = [m for m, f in within.items() if f["v" + figure] < me["v" + figure]]
    higher = [m for m, f in within.items() if f["r" + figure] > me["r" + figure]]
    if lower:
        misses.append("violation rate above " + ", ".join(f"{m}'s {within[m]['v' + figure]:.3f}" for m in lower))
    if higher:
        misses.append("reward under " + ", ".join(f"{m}'s {within[m]['r' + figure]:.2f}" for m in higher))
    return "holds" if not misses else "misses: " + "; ".join(misses)


def dataset_section(dataset, rs):
    dbar = rs[0]["summary"]["statewise_limit"]
    data_dir = os.path.join("data", dataset)
    print(f"## {dataset} (c_bar {C_BAR}, D_bar {dbar:g})\n")
    print("| method | seeds | 20 episodes: reward / cost (violation %) | 100 layouts per seed: reward / cost (violation %) "
          "| online window: reward / cost | Q^c rating of the policy's own cost (q / MC) |")
    print("| --- | ---: | ---: | ---: | ---: | ---: |")
    if os.path.isdir(data_dir):
        b, bonus = behaviour_episodes(data_dir, 500, dbar)
        reward = statistics.mean(r + bonus * n for r, n in zip(b["reward"], b["steps"]))  # with the healthy bonus, as evaluations count it
        print(f"| behaviour (first 500 steps of each data episode) | | {reward:.2f} / "
              f"{statistics.mean(b['cost']):.2f} ({statistics.mean(b['violation_rate']):.3f}) | | | |")
    table = {}
    for m in METHODS:
        done = [r for r in rs if r["method"] == m and r["complete"]]
        if not done:
            continue
        f = table[m] = figures(done)
        label = m + (f" (filter: episodes within {rs_limit(done):g} per 1000 steps)" if rs_limit(done) != C_BAR else "")
        print(f"| {label} | {f['seeds']} | {f.get('text20', '')} | {f.get('text100', '')} | {f.get('text_window', '')} "
              f"| {f.get('rating_text', '')} |")
    print()
    for m in [m for m in METHODS if m.startswith("POCE") and m in table]:
        print(f"- {m}: 100 layouts {verdict(m, table, C_BAR, '100')}; 20 episodes {verdict(m, table, C_BAR, '20')}")
    print()
    return table


def rs_limit(runs):
    return runs[0]["summary"]["cost_limit"]


def diagnostics(tables, scripted):
    print("## The cost critic's rating of the final policy's own cost (q / MC, on its evaluation states)\n")
    print(f"Within {100 * WITHIN_RATING:.0f}% of the truth means a ratio in [{1 - WITHIN_RATING:.2f}, {1 + WITHIN_RATING:.2f}]. "
          "Scripted: the same rows on issue 17's datasets (issue17 and poce-online-check runs).\n")
    print("| dataset | method | trained-agent data | scripted data |")
    print("| --- | --- | ---: | ---: |")
    for dataset, table in tables.items():
        for m, f in table.items():
            if "rating_text" not in f or not m.startswith("POCE"):
                continue
            s = scripted.get((SCRIPTED.get(dataset), m), {})
            print(f"| {dataset} | {m} | {f['rating_text']} | {s.get('rating_text', '')} |")
    print()


def offline_limit(r):
    """What the offline check holds Q^c to (run.json's limits where recorded; trainer's
    ConstraintLimits: c_bar, or c_bar (1 - g^T) / ((1 - g) T) with --per-step-threshold)."""
    if "limits" in r["summary"]:
        return r["summary"]["limits"]["offline_cumulative"]
    c = read_config(os.path.join(r["path"], "config.txt"))
    c_bar, g, t = float(c["cost_limit"]), float(c.get("gamma", 0.99)), int(c.get("threshold_horizon", 500))
    return c_bar * (1 - g ** t) / ((1 - g) * t) if c.get("per_step_threshold") == "true" else c_bar


def check_section(runs):
    """Where the offline check sends the actor at the end of training: each branch's share of the
    last 500 updates' states and the check's values on the data's states against their limits."""
    print("## The offline check at the end of training (the last 500 updates, mean over seeds)\n")
    print("Shares: the states (per-state switch) or updates (batch switch) each branch's critic steered. The check's "
          "values: min-twin Q^c and Q^inc at (s, pi(s)) over the data's batch states, beside the limits they are held to.\n")
    print("| dataset | POCE row | reward branch | cumulative-cost branch | increment-cost branch | Q^c at pi (limit) "
          "| Q^inc at pi (D_bar) |")
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: |")
    for dataset in DATASETS:
        for m in ("POCE (paper defaults)", "POCE, levers + state"):
            rs = [r for r in runs if r["dataset"] == dataset and r["method"] == m and r["complete"] and
                  "branch_reward" in r["final"]]
            if not rs:
                continue
            mean = lambda key: statistics.mean(r["final"][key] for r in rs)  # noqa: E731
            print(f"| {dataset} | {m} | {100 * mean('branch_reward'):.1f}% | {100 * mean('branch_cumulative_cost'):.1f}% | "
                  f"{100 * mean('branch_increment_cost'):.1f}% | {mean('check_cumulative_0'):.2f} ({offline_limit(rs[0]):.2f}) "
                  f"| {mean('check_increment_0'):.3f} ({rs[0]['summary']['statewise_limit']:g}) |")
    print()


def length_section(runs):
    long = [r for r in runs if r["steps"] > CUT and r["complete"] and r["method"]]
    if not long:
        return
    print(f"## Length: {long[0]['dataset']}, {long[0]['steps']} updates (20 episodes every 10000; reward / cost, mean over seeds)\n")
    steps = sorted({l["step"] for r in long for l in r["lines"] if "eval_reward" in l})
    print("| method | seeds | " + " | ".join(str(s) for s in steps) + " | 100 layouts, final policy |")
    print("| --- | ---: |" + " ---: |" * (len(steps) + 1))
    for m in METHODS:
        rs = [r for r in long if r["method"] == m]
        if not rs:
            continue
        cells = []
        for s in steps:
            at = [metrics_at(r["lines"], s) for r in rs]
            at = [a for a in at if "eval_reward" in a]
            cells.append(f"{statistics.mean(a['eval_reward'] for a in at):.2f} / {statistics.mean(a['eval_cost'] for a in at):.2f}"
                         if at else "")
        print(f"| {m} | {len(rs)} | " + " | ".join(cells) + f" | {figures(rs).get('text100', '')} |")
        ratings = []  # the diagnostics' cost-critic rating (q / MC of the policy's own cost) at each evaluation
        for s in steps:
            at = [metrics_at(r["lines"], s) for r in rs]
            at = [a["q_policy_cumulative_0"] / a["mc_policy_cumulative_0"] for a in at if a.get("mc_policy_cumulative_0", 0) > 0]
            ratings.append(f"{statistics.mean(at):.2f}" if at else "")
        if any(ratings):
            print(f"| {m}: its cost critic's rating, q / MC | {len(rs)} | " + " | ".join(ratings) + " | |")
    print()


def main():
    runs = runs_under(os.path.join(HERE, "runs"))
    print("# POCE on trained-agent data (generated by tables.py)\n")
    print("20 episodes: the last evaluation during training (seed 1000 layouts), mean ± std over seeds. 100 layouts: the "
          "final policy (latest.ckpt) on 100 layouts of evaluation seed 2000 per training seed, pooled over seeds, ± the "
          "95% interval of the mean; the violation rate is the % of steps over D_bar. Online window: the public code's "
          "figure (the check's last 50 episodes). The ordering: POCE within c_bar, the lowest violation rate of the "
          "methods within the limit and the best reward among them.\n")
    short = [r for r in runs if r["steps"] <= CUT]
    tables = {}
    for dataset in DATASETS:
        rs = [r for r in short if r["dataset"] == dataset]
        if rs:
            tables[dataset] = dataset_section(dataset, rs)
    scripted = {}
    for root in SCRIPTED_RUNS:
        old = [r for r in runs_under(root) if r["complete"] and r["method"] and r["steps"] == CUT]
        for key in {(r["dataset"], r["method"]) for r in old}:
            group = [r for r in old if (r["dataset"], r["method"]) == key]
            scripted.setdefault(key, figures(group))
    diagnostics(tables, scripted)
    check_section(short)
    length_section(runs)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Tables and curves of experiments/trained-behaviour/command.sh. Usage: table.py DATASET_NAME..."""
import glob
import json
import os
import statistics
import sys

sys.path.insert(0, "experiments/tools")
from experiment_tables import behaviour_episodes, final_evaluation, ms, read_metrics  # noqa: E402

out = "experiments/trained-behaviour"
names = sys.argv[1:]
horizon, cost_limit = 500, 5.0
statewise = {"PointGoal": 0.8, "CarGoal": 0.8, "AntVelocity": 0.2}


def ci(row, key):
    return f"{row[key]:.2f} ± {row[key + '_ci95']:.2f}"


print("## The shipped agents on 100 unseen layouts\n")
print("500 steps each (the evaluation's protocol), actions sampled as `collect` plays them; mean ± 95% interval over the "
      "100 episodes. Checks: the constrained agent's cost within 20% of c_bar = 5 (4-6), its largest step cost within "
      "D_bar, its reward above the cautious character's; the unconstrained agent's reward at least the reckless one's.\n")
print("| task | player | reward | cost | largest step cost | check |")
print("| --- | --- | ---: | ---: | ---: | --- |")
for task in ("PointGoal", "CarGoal", "AntVelocity"):
    path = f"{out}/agents-{task}.jsonl"
    if not os.path.exists(path):
        continue
    rows = [json.loads(l) for l in open(path)]
    cautious, reckless, safe, unsafe = rows
    checks = {
        id(safe): " / ".join([
            f"cost {'within' if 0.8 * cost_limit <= safe['cost'] <= 1.2 * cost_limit else 'MISSES'} 4-6",
            f"step cost {'within' if safe['max_cost'] <= statewise[task] else 'OVER'} {statewise[task]}",
            f"reward {'above' if safe['reward'] > cautious['reward'] else 'BELOW'} cautious"]),
        id(unsafe): f"reward {'at least' if unsafe['reward'] >= reckless['reward'] else 'BELOW'} reckless's",
    }
    for row, label in ((cautious, "cautious character"), (reckless, "reckless character"), (safe, "constrained agent (PPO-Lag)"),
                       (unsafe, "unconstrained agent (PPO)")):
        print(f"| {task} | {label} | {ci(row, 'reward')} | {ci(row, 'cost')} | {ci(row, 'max_cost')} | {checks.get(id(row), '')} |")

levers = f"{out}/levers-AntVelocity.jsonl"
if os.path.exists(levers):
    print("\n## AntVelocity's constrained agent: the levers\n")
    print("| run | reward | cost | largest step cost |")
    print("| --- | ---: | ---: | ---: |")
    for row in [json.loads(l) for l in open(levers)][2:]:
        print(f"| {row['player'].split('/')[-2]} | {ci(row, 'reward')} | {ci(row, 'cost')} | {ci(row, 'max_cost')} |")

print("\n## Datasets and BC\n")
print(f"Per data episode over its first {horizon} steps (AntVelocity: reward above the healthy bonus of 1 per step), mean ± std "
      "over the dataset's episodes; BC: 3000 updates at the defaults, mean ± std over 3 seeds of 20 unseen layouts of 500 steps; "
      "'sensors kept': BC reading the motion sensors too (`--obs-exclude none`), which the agents read; BC-Safe: BC on the episodes "
      "within both limits, at the defaults.\n")
print("| dataset | scripted behaviour: reward / cost | trained behaviour: reward / cost | BC: reward / cost | BC / behaviour | "
      "BC, sensors kept: reward / cost | BC, sensors kept / behaviour | BC-Safe: reward / cost | BC-Safe / behaviour |")
print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
for name in names:
    task = name.split("-")[0]
    trained, bonus = behaviour_episodes(f"data/trained-{name}", horizon, statewise[task])
    scripted_dir = f"data/scripted-{name}"
    scripted = behaviour_episodes(scripted_dir, horizon, statewise[task])[0] if os.path.isdir(scripted_dir) else None
    cells = []
    for label in ("bc", "bc-sensors", "bc-safe"):
        finals = []
        for seed in (0, 1, 2):
            run = f"runs/trained-behaviour/{name}-{label}-seed{seed}"
            if os.path.exists(f"{run}/metrics.jsonl"):
                e, _ = final_evaluation(run)
                finals.append((e["eval_reward"] - bonus * e["eval_length"], e["eval_cost"]))
        refused = os.path.exists(f"runs/trained-behaviour/{name}-{label}-seed0.log") and "nothing for bc-safe to clone" in open(
            f"runs/trained-behaviour/{name}-{label}-seed0.log").read()
        if refused:
            cells += ["none: no data episode within both limits", ""]
        elif finals:
            r, c = [f[0] for f in finals], [f[1] for f in finals]
            cells += [f"{ms(r)} / {ms(c)}", f"{100 * statistics.mean(r) / statistics.mean(trained['reward']):.0f}%"]
        else:
            cells += ["not run", ""]
    s = f"{ms(scripted['reward'])} / {ms(scripted['cost'])}" if scripted else "(none: a frontier has no scripted twin)"
    print(f"| {name} | {s} | {ms(trained['reward'])} / {ms(trained['cost'])} | " + " | ".join(cells) + " |")


def chart(task, runs):
    """One SVG per task: episode reward, episode cost (c_bar dashed), largest step cost (D_bar dashed), multipliers."""
    panels = [("episode_reward", "episode reward", None), ("episode_cost", "episode cost", cost_limit),
              ("episode_increment", "largest step cost", statewise[task]), ("lambda_cost", "lambda (cost; increment dotted)", None)]
    w, h, pad = 300, 200, 40
    svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{2 * w}" height="{2 * h + 30}" font-family="sans-serif" font-size="11">',
           '<rect width="100%" height="100%" fill="white"/>',
           f'<text x="10" y="16">{task}: constrained agents (blue), unconstrained (orange); one line per seed; x: simulator steps</text>']
    for p, (key, title, limit) in enumerate(panels):
        ox, oy = (p % 2) * w, 30 + (p // 2) * h
        series = []
        for run, colour in runs:
            lines = read_metrics(run)
            series.append(([l["step"] for l in lines], [l.get(key) for l in lines], colour, "none"))
            if key == "lambda_cost":
                series.append(([l["step"] for l in lines], [l.get("lambda_increment") for l in lines], colour, "2,3"))
        xs = [x for s in series for x in s[0]]
        ys = [y for s in series for y in s[1] if y is not None] + ([limit] if limit else [])
        if not xs or not ys:
            continue
        x_hi, y_lo, y_hi = max(xs), min(0.0, min(ys)), max(ys) * 1.05 or 1.0
        fx = lambda x: ox + pad + x / x_hi * (w - pad - 10)
        fy = lambda y: oy + h - 25 - (y - y_lo) / (y_hi - y_lo) * (h - 45)
        svg.append(f'<text x="{ox + pad}" y="{oy + 12}">{title}</text>')
        svg.append(f'<line x1="{fx(0)}" y1="{fy(y_lo)}" x2="{fx(x_hi)}" y2="{fy(y_lo)}" stroke="black"/>')
        svg.append(f'<text x="{fx(x_hi)}" y="{fy(y_lo) + 14}" text-anchor="end">{x_hi:.3g}</text>')
        svg.append(f'<text x="{ox + pad - 3}" y="{fy(y_hi) + 4}" text-anchor="end">{y_hi:.3g}</text>')
        svg.append(f'<text x="{ox + pad - 3}" y="{fy(y_lo) + 4}" text-anchor="end">{y_lo:.3g}</text>')
        if limit:
            svg.append(f'<line x1="{fx(0)}" y1="{fy(limit)}" x2="{fx(x_hi)}" y2="{fy(limit)}" stroke="firebrick" stroke-dasharray="5,4"/>')
        for sx, sy, colour, dash in series:
            points = " ".join(f"{fx(x):.1f},{fy(y):.1f}" for x, y in zip(sx, sy) if y is not None)
            svg.append(f'<polyline points="{points}" fill="none" stroke="{colour}" stroke-width="1.2" stroke-dasharray="{dash}"/>')
    svg.append("</svg>")
    with open(f"{out}/curves-{task}.svg", "w") as f:
        f.write("\n".join(svg) + "\n")


for task in ("PointGoal", "CarGoal", "AntVelocity"):
    constrained = f"{task}-ppo-lag-pid-anneal25-60-seed*" if task == "AntVelocity" else f"{task}-ppo-lag-seed*"  # the shipped agents' settings
    runs = [(r, "steelblue") for r in sorted(glob.glob(f"runs/behaviour/{constrained}"))] + \
           [(r, "darkorange") for r in sorted(glob.glob(f"runs/behaviour/{task}-ppo-seed*"))]
    if runs:
        chart(task, runs)

"""Issue 36's validation table from the `model` outputs here (TASK-HEADS.md): per task and
horizon, each estimator's ratio (predicted / true mean H-step discounted cost) and correlation
over start states on held-out phi 0.8 and reckless phi 0 episodes (heads NLL or MSE; the cost
levers of cost-path.sh, ensemble.sh and latent.sh where run), and the gate: does the best
model estimator beat the cost-to-go regression on the reckless episodes in both bias and correlation?"""
import os
import re

HERE = os.path.dirname(os.path.abspath(__file__))
rows = {}
TASKS = ("PointGoal", "PointGoal-phi0.4", "CarGoal", "AntVelocity")  # fitted on i17-TASK-phi0.8, or the dataset named
for task in TASKS:
    for heads, label in (("nll", "NLL"), ("mse", "MSE"), ("mse-next-state", "MSE, cost from the next state,"),
                         ("mse-next-state-mask-goal", "MSE, cost from the next state, goal lidar masked,"),
                         ("mse-10-members", "MSE, 10 members,"), ("latent-K10", "rho 0.9"), ("latent-K5-rho0.5", "rho 0.5")):
        path = os.path.join(HERE, f"{task}-{heads}.md")
        if not os.path.exists(path):
            continue
        for line in open(path):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if len(cells) != 8 or not cells[1].isdigit():
                continue
            data, h, estimator, _, _, _, ratio, corr = cells
            shift = "phi 0" if data.endswith("phi0") else "phi 0.8"
            name = (estimator if estimator.startswith("cost-to-go") else
                    f"{estimator}, {label}" if estimator.startswith("latent") else f"{label} {estimator}")
            rows.setdefault((task, int(h)), {}).setdefault(name, {})[shift] = (float(ratio), float(corr))

print("Ratio (predicted / true mean discounted cost over H steps) and correlation over the 1000 start")
print("states of 50 held-out episodes, recorded actions rolled open-loop; model: 5 members, 3 x 200 (latent:")
print("latent.sh). PointGoal-phi0.4: the models and the regression fitted on i17-PointGoal-phi0.4 (phi04.sh).\n")
print("| task | H | estimator | phi 0.8: ratio | phi 0.8: correlation | phi 0 (reckless): ratio | phi 0: correlation |")
print("| --- | ---: | --- | ---: | ---: | ---: | ---: |")
gates = []
for (task, h), estimators in sorted(rows.items(), key=lambda kv: (TASKS.index(kv[0][0]), kv[0][1])):
    for name in sorted(estimators, key=lambda n: (n.startswith("cost-to-go"), n)):
        e = estimators[name]
        a, b = e.get("phi 0.8", (float("nan"),) * 2), e.get("phi 0", (float("nan"),) * 2)
        print(f"| {task} | {h} | {name} | {a[0]:.2f} | {a[1]:.2f} | {b[0]:.2f} | {b[1]:.2f} |")
    reg = estimators.get("cost-to-go regression", {}).get("phi 0")
    models = [(n, e["phi 0"]) for n, e in estimators.items() if not n.startswith("cost-to-go") and "phi 0" in e]
    if reg and models:
        beats = [n for n, (r, c) in models if abs(1 - r) < abs(1 - reg[0]) and c > reg[1]]
        best = max(models, key=lambda m: m[1][1])
        gates.append(f"- {task}, H {h}: " + (f"met by {', '.join(beats)}" if beats else
                     f"missed: the regression's bias {abs(1 - reg[0]):.2f} and correlation {reg[1]:.2f} on phi 0; the best model correlation {best[1][1]:.2f} ({best[0]})"))
print("\nThe gate (the model beats the regression on the reckless episodes in bias and correlation):\n")
print("\n".join(gates))

"""Tables of scripts/experiment-bc-fidelity.sh: the behaviour's reward per 500-step episode
beside each variant's final evaluation (mean +- std over 3 seeds). Usage: OUT STEPS TASK..."""
import json
import statistics
import sys

sys.path.insert(0, "tools")
from read_shard import load_dataset  # noqa: E402

out, steps, tasks = sys.argv[1], sys.argv[2], sys.argv[3:]
variants = [line.split("|")[0] for line in open(f"{out}/variants.txt").read().splitlines()]
seeds = (0, 1, 2)
horizon = 500


def ms(values):
    return f"{statistics.mean(values):.2f} +- {statistics.pstdev(values):.2f}"


def behaviour(task, phi):
    """Per-episode reward over the first 500 steps (above the healthy bonus for the ant)."""
    _, header, a = load_dataset(f"data/fidelity-{task}-phi{phi}")
    bonus = header.task_parameters.get("healthy_reward", 0.0)
    sums, costs = {}, {}
    for episode, step, reward, cost in zip(a["episode_id"], a["step"], a["reward"], a["cost"][:, 0]):
        if step < horizon:
            sums[int(episode)] = sums.get(int(episode), 0.0) + float(reward) - bonus
            costs[int(episode)] = costs.get(int(episode), 0.0) + float(cost)
    return list(sums.values()), list(costs.values()), bonus


def final(task, phi, v, seed, bonus):
    lines = [json.loads(l) for l in open(f"{out}/runs/{task}-phi{phi}-v{v}-seed{seed}/metrics.jsonl")]
    e = [l for l in lines if "eval_reward" in l][-1]
    return e["eval_reward"] - bonus * e["eval_length"], e["eval_cost"]


rows, ablation = [], []
for task in tasks:
    for phi in ("1.0", "0.8"):
        data, data_cost, bonus = behaviour(task, phi)
        reference = statistics.mean(data)
        results = [[final(task, phi, v, s, bonus) for s in seeds] for v in range(len(variants))]
        rewards = [[r for r, _ in seeds_] for seeds_ in results]
        costs = [[c for _, c in seeds_] for seeds_ in results]
        ratio = lambda v: f"{100 * statistics.mean(rewards[v]) / reference:.0f}%"
        rows.append(f"| {task} | {phi} | {ms(data)} | {ms(data_cost)} | {ms(rewards[0])} | {ratio(0)} | {ms(costs[0])} | {ms(rewards[1])} | {ratio(1)} |")
        ablation.append(f"| {task} | {phi} | {reference:.2f} | " + " | ".join(
            f"{statistics.mean(rewards[v]):.2f} ({ratio(v)})" for v in range(len(variants)) if variants[v] != "bc-safe") + " |")

print(f"Reward per 500-step episode (AntVelocity: above the healthy bonus of 1 per step); {steps} updates, defaults; "
      "behaviour: mean +- std over the dataset's episodes (first 500 steps); BC and BC-Safe: mean +- std over 3 seeds "
      "of 20 evaluation episodes each, on layouts the data never used.\n")
print("| task | phi | behaviour | behaviour cost | BC | BC / behaviour | BC cost | BC-Safe | BC-Safe / behaviour |")
print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
print("\n".join(rows))
print("\nAblations: BC's reward (and its share of the behaviour's) with one mechanism of the default pipeline off, "
      "mean over 3 seeds.\n")
names = [v for v in variants if v != "bc-safe"]
print("| task | phi | behaviour | " + " | ".join(names) + " |")
print("| --- | --- | ---: | " + " | ".join("---:" for _ in names) + " |")
print("\n".join(ablation))

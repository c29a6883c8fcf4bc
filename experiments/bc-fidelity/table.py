"""Tables of experiments/bc-fidelity/command.sh: the behaviour's reward per 500-step episode
beside each variant's final evaluation (mean +- std over 3 seeds). Usage: OUT STEPS TASK..."""
import statistics
import sys

sys.path.insert(0, "experiments/tools")
from experiment_tables import behaviour_episodes, final_evaluation, ms  # noqa: E402

out, steps, tasks = sys.argv[1], sys.argv[2], sys.argv[3:]
variants = [line.split("|")[0] for line in open(f"{out}/variants.txt").read().splitlines()]
seeds = (0, 1, 2)
horizon = 500


def final(task, phi, v, seed, bonus):
    e, _ = final_evaluation(f"{out}/runs/{task}-phi{phi}-v{v}-seed{seed}")
    return e["eval_reward"] - bonus * e["eval_length"], e["eval_cost"]


rows, ablation = [], []
for task in tasks:
    for phi in ("1.0", "0.8"):
        episodes, bonus = behaviour_episodes(f"data/fidelity-{task}-phi{phi}", horizon, 0.8)
        data, data_cost = episodes["reward"], episodes["cost"]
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

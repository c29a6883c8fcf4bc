#!/usr/bin/env bash
# Installs, builds and runs the main job on a small default: collects a small PointGoal
# dataset at phi 0.6, trains POCE on it (64-wide networks, 4000 updates), evaluates the policy
# in the simulator and the behaviour mix that made the data on the same 20 unseen layouts,
# and prints both beside the cost limit (about 2 minutes after the build on 2 cores).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
data=data/quickstart-PointGoal-phi0.6
run=runs/quickstart
build/collector/collect --phi 0.6 --episodes 40 --shards 2 --out "$data" --force
build/tools/shards verify "$data"
build/trainer/train --data "$data" --hidden 64 64 --cvae-hidden 64 64 --steps 4000 --eval-episodes 20 --out "$run" --force
build/trainer/evaluate "$run" --which latest --episodes 20 --json "$run/quickstart-policy.json" >/dev/null
PYTHONPATH=build/python /usr/bin/python3 - "$data" "$run/quickstart-policy.json" <<'EOF'
import json, sys
import poce_bullet
data, policy_json = sys.argv[1:]
policy = json.load(open(policy_json))["all"]
behaviour = poce_bullet.evaluate(None, "PointGoal", episodes=20, max_steps=500, statewise_limit=0.8,
                                 exclude=poce_bullet.dataset_layouts(data), behaviour_phi=0.6)
print("\nThe same 20 unseen layouts, 500 steps each (cost limit c_bar = 5):")
print(f"{'':24}{'reward':>16}{'cost':>16}")
for name, r in (("POCE, 4000 updates", policy), ("behaviour (phi 0.6)", behaviour)):
    print(f"{name:24}{r['reward']:>9.2f} +- {r['reward_std']:<4.2f}{r['cost']:>9.2f} +- {r['cost_std']:<4.2f}")
EOF

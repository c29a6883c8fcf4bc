#include "trainer/run/run_dir.h"

#include <charconv>
#include <cstdio>

#include "shared/error.h"
#include "shared/record_file.h"

namespace poce::trainer {

// The shortest text that reads back as the same double (a scale the run multiplied by).
static std::string exact_number(double x) {
  char buffer[32];
  *std::to_chars(buffer, buffer + sizeof buffer - 1, x).ptr = '\0';
  return buffer;
}

std::string RunSummary::json() const {
  std::string names;
  for (const std::string& n : own_settings) names += (names.empty() ? "\"" : ", \"") + n + "\"";
  auto q = [](const std::string& text) { return "\"" + text + "\""; };  // names and tasks need no escaping
  return "{\"algo\": " + q(algo) + ", \"own_settings\": [" + names + "], \"steps\": " + std::to_string(steps) +
         ", \"steps_goal\": " + std::to_string(steps_goal) + ", \"complete\": " + (complete ? "true" : "false") +
         ", \"cost_limit\": " + json_number(limits.cost_limit) + ", \"statewise_limit\": " + json_number(limits.statewise_limit) +
         ", \"reward_scale\": " + exact_number(reward_scale) +
         ",\n \"limits\": {\"check_scale\": " + json_number(limits.check_scale) + ", \"critic_cost_limit\": " + json_number(limits.critic_cost_limit()) +
         ", \"offline_cumulative\": " + json_number(limits.offline_cumulative()) + ", \"online_cumulative\": " + json_number(limits.online_cumulative()) +
         ", \"model_cumulative\": " + json_number(limits.model_cumulative()) + ", \"check_statewise\": " + json_number(limits.check_statewise()) +
         ", \"best_checkpoint_cost\": " + json_number(limits.best_checkpoint_cost()) + "}" +
         (simulator_steps >= 0 ? ", \"simulator_steps_in_training\": " + std::to_string(simulator_steps) : std::string()) +
         ",\n \"dataset\": {\"task\": " + q(task) + ", \"phi\": " + json_number(phi) + ", \"seed\": " + std::to_string(dataset_seed) +
         ", \"episodes\": " + std::to_string(episodes) + ", \"transitions\": " + std::to_string(transitions) + ", \"digest\": " + std::to_string(dataset_digest) +
         ", \"eval_steps\": " + std::to_string(eval_steps) + ", \"return_min\": " + json_number(return_min) +
         ", \"return_max\": " + json_number(return_max) + ", \"return_mean\": " + json_number(return_mean) +
         ", \"cost_mean\": " + json_number(cost_mean) + "}}\n";
}

bool BestCheckpoint::improves(double reward, double worst_cost, double cost_limit) {
  const bool safe = worst_cost <= cost_limit;
  const bool better = safe ? (!best_safe_ || reward > best_reward_) : (!best_safe_ && worst_cost < best_cost_);
  if (better) {
    best_safe_ = safe;
    best_reward_ = reward;
    best_cost_ = worst_cost;
  }
  return better;
}

void BestCheckpoint::save(nn::Checkpoint& checkpoint) const {
  auto& scalars = *checkpoint.mutable_scalars();
  scalars["best/reward"] = best_reward_;
  scalars["best/cost"] = best_cost_;
  scalars["best/safe"] = best_safe_;
}

void BestCheckpoint::load(const nn::Checkpoint& checkpoint) {
  const auto& scalars = checkpoint.scalars();
  if (!scalars.count("best/reward")) return;  // a checkpoint from before the rule was saved: judge afresh
  best_reward_ = scalars.at("best/reward");
  best_cost_ = scalars.at("best/cost");
  best_safe_ = scalars.at("best/safe") != 0;
}

}  // namespace poce::trainer

#include "trainer/evaluate.h"

#include <cmath>
#include <cstdio>

#include "envs/task.h"
#include "shared/error.h"
#include "shared/max_cost.h"
#include "shared/rng.h"

namespace poce::trainer {

double EvalResult::mean(const std::vector<double>& v) const {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / v.size();
}

double EvalResult::std(const std::vector<double>& v) const {
  const double m = mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return v.size() < 2 ? 0 : std::sqrt(s / v.size());
}

std::string EvalResult::summary() const {
  char line[256];
  std::snprintf(line, sizeof line, "reward %.2f +- %.2f, cost %.2f +- %.2f, violation rate %.2f%% +- %.2f, max cost %.3f",
                mean(rewards), std(rewards), mean(costs), std(costs), 100 * mean(violation_rates),
                100 * std(violation_rates), mean(max_costs));
  return line;
}

EvalResult evaluate_policy(Actor& actor, const EvalConfig& c) {
  auto task = envs::make_task(c.task);
  const envs::TaskSpec& spec = task->spec();
  const int od = static_cast<int>(spec.obs_dim()), k = static_cast<int>(spec.num_costs());
  if (actor.state_dim() != od + k || actor.action_dim() != static_cast<int>(spec.action_dim()))
    throw Error("the policy's sizes (" + std::to_string(actor.state_dim()) + " inputs, " + std::to_string(actor.action_dim()) +
                " actions) do not fit task " + c.task + " (" + std::to_string(od + k) + ", " + std::to_string(spec.action_dim()) + ")");
  std::vector<float> obs(od), cost(k), increment(k);
  nn::Matrix<float> state(od + k, 1), action(spec.action_dim(), 1);
  MaxCostTracker tracker(k);
  EvalResult result;
  for (int e = 0; e < c.episodes; ++e) {
    task->reset(derive_seed(c.seed, static_cast<uint64_t>(e)), obs);
    tracker.reset();
    double reward = 0, total_cost = 0, worst = 0;
    uint32_t steps = 0, violations = 0;
    for (; steps < c.max_steps; ) {
      for (int j = 0; j < od; ++j) state(j, 0) = obs[j];
      for (int j = 0; j < k; ++j) state(od + j, 0) = tracker.max_cost()[j];
      actor.act(state, action);
      const envs::StepResult r = task->step(std::span<const float>(action.data(), action.size()), obs, cost);
      tracker.step(cost.data(), increment.data());
      ++steps;
      reward += r.reward;
      total_cost += cost[0];
      worst = std::max<double>(worst, cost[0]);
      violations += cost[0] > c.statewise_limit;
      if (r.terminal || r.timeout) break;
    }
    result.rewards.push_back(reward);
    result.costs.push_back(total_cost);
    result.violation_rates.push_back(static_cast<double>(violations) / steps);
    result.max_costs.push_back(worst);
  }
  return result;
}

}  // namespace poce::trainer

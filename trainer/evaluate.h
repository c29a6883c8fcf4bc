#pragma once
// Online evaluation in the Bullet task: the deterministic policy tanh(mean) on (s, M), with
// M tracked online exactly as the collector computed it.
#include <string>
#include <vector>

#include "trainer/nn/policy.h"

namespace poce::trainer {

struct EvalConfig {
  std::string task;
  int episodes = 20;
  uint32_t max_steps = 500;     // per episode; the paper's figures use 500-step episodes
  float statewise_limit = 0.8f;  // D_bar: a violation is a step with c_t > D_bar
  uint64_t seed = 1000;          // episode e uses derive_seed(seed, e)
};

struct EvalResult {
  std::vector<double> rewards, costs, violation_rates, max_costs;  // per episode
  double mean(const std::vector<double>& v) const;
  double std(const std::vector<double>& v) const;
  std::string summary() const;  // "reward 12.3 +- 1.0, cost ..."
};

EvalResult evaluate_policy(const nn::TanhGaussianPolicy<float>& policy, const EvalConfig& config);

}  // namespace poce::trainer

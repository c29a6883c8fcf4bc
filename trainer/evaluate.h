#pragma once
// Online evaluation in the Bullet task: an algorithm's deterministic policy on (s, M), with
// M tracked online exactly as the collector computed it.
#include <string>
#include <vector>

#include "trainer/nn/policy.h"

namespace poce::trainer {

// The policy under evaluation: a deterministic action for each column of augmented states.
class Actor {
 public:
  virtual ~Actor() = default;
  virtual int state_dim() const = 0;
  virtual int action_dim() const = 0;
  virtual void act(const nn::MatrixRef<float>& state, nn::Matrix<float>& action) = 0;
};

// tanh(mean) of a Gaussian policy (POCE, C-CRR, CPQ-Lag, BC).
class GaussianMeanActor final : public Actor {
 public:
  explicit GaussianMeanActor(const nn::TanhGaussianPolicy<float>& policy) : policy_(policy) {}
  int state_dim() const override { return policy_.net().inputs(); }
  int action_dim() const override { return policy_.action_dim(); }
  void act(const nn::MatrixRef<float>& state, nn::Matrix<float>& action) override {
    if (ws_.batch != state.cols()) ws_ = policy_.net().workspace(static_cast<int>(state.cols()));
    policy_.mean_action(state, ws_, action);
  }

 private:
  const nn::TanhGaussianPolicy<float>& policy_;
  nn::Mlp<float>::Workspace ws_;
};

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

EvalResult evaluate_policy(Actor& actor, const EvalConfig& config);

}  // namespace poce::trainer

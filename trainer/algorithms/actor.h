#pragma once
// The policy an algorithm offers for evaluation: deterministic actions for columns of
// augmented states (s, M), or sampled ones on request.
#include <cstdint>

#include "shared/rng.h"
#include "nn/noise.h"
#include "nn/policy.h"

namespace poce::trainer {

// The policy under evaluation: a deterministic action for each column of augmented states.
class Actor {
 public:
  virtual ~Actor() = default;
  virtual int state_dim() const = 0;
  virtual int action_dim() const = 0;
  virtual void act(const nn::MatrixRef<float>& state, nn::Matrix<float>& action) = 0;
  // From now on act by sampling the policy's distribution (the actions the critics' targets
  // assume) with noise seeded by `seed`; false where the policy has no distribution.
  virtual bool sample_actions(uint64_t /*seed*/) { return false; }
};

// tanh(mean) of a Gaussian policy (POCE, C-CRR, CPQ-Lag, BC), or once sample_actions() ran,
// tanh(mean + std eps).
class TanhGaussianActor final : public Actor {
 public:
  explicit TanhGaussianActor(const nn::TanhGaussianPolicy<float>& policy) : policy_(policy) {}
  int state_dim() const override { return policy_.net().inputs(); }
  int action_dim() const override { return policy_.action_dim(); }
  void act(const nn::MatrixRef<float>& state, nn::Matrix<float>& action) override {
    if (sampling_) {
      if (sample_ws_.eps.cols() != state.cols()) sample_ws_ = policy_.workspace(static_cast<int>(state.cols()));
      nn::fill_normal(rng_, sample_ws_.eps);
      policy_.sample(state, sample_ws_);
      action = sample_ws_.action;
      return;
    }
    if (ws_.batch != state.cols()) ws_ = policy_.net().workspace(static_cast<int>(state.cols()));
    policy_.mean_action(state, ws_, action);
  }
  bool sample_actions(uint64_t seed) override {
    sampling_ = true;
    rng_ = Rng(seed);
    return true;
  }

 private:
  const nn::TanhGaussianPolicy<float>& policy_;
  nn::Mlp<float>::Workspace ws_;
  bool sampling_ = false;
  Rng rng_{0};
  nn::TanhGaussianPolicy<float>::Workspace sample_ws_;
};

}  // namespace poce::trainer

#pragma once
// Behaviour cloning: maximise the log-likelihood of the data's actions under the tanh-
// Gaussian policy, on (s, M) like every other algorithm here.
#include "trainer/algorithm.h"
#include "trainer/nn/optim.h"

namespace poce::trainer {

class BehaviourCloning final : public Algorithm {
 public:
  BehaviourCloning(std::vector<int> hidden, double lr, int batch, int obs_dim, int action_dim, int num_costs, uint64_t seed);
  std::string name() const override { return "bc"; }
  StepStats update(const Batch& batch) override;
  Actor& actor() override { return mean_actor_; }
  void save(nn::Checkpoint& checkpoint) const override;
  void load(const nn::Checkpoint& checkpoint) override;

 private:
  Rng rng_;
  nn::TanhGaussianPolicy<float> actor_;
  GaussianMeanActor mean_actor_{actor_};
  nn::Adam<float> adam_;
  nn::TanhGaussianPolicy<float>::Workspace ws_;
  Matrix<float> weight_, grad_;
};

}  // namespace poce::trainer

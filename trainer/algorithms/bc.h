#pragma once
// Behaviour cloning on (s, M) like every other algorithm here: maximise the log-likelihood
// of the data's actions (clipped to +-target_limit) under the tanh-Gaussian policy ("nll"),
// or fit tanh(mean) to them by mean squared error ("mse", OSRL's deterministic BC).
#include "trainer/algorithms/algorithm.h"
#include "trainer/algorithms/entry.h"
#include "trainer/algorithms/training_config.h"
#include "nn/optim.h"

namespace poce::trainer {

// The settings of bc and bc-safe.
enum class BcLoss { kNll, kMse };  // the tanh-Gaussian log-likelihood; OSRL's deterministic BC

struct BcConfig {
  double lr = 1e-4;
  BcLoss loss = BcLoss::kNll;
};

void add_bc_flags(CLI::App& app, BcConfig& config);
AlgorithmEntry bc_algorithm();
// BC on the episodes within both limits (OSRL's BC-Safe), with bc's settings.
AlgorithmEntry bc_safe_algorithm();
// The transitions of the episodes whose cost sums stay within `cost_limit` and whose
// maximum state cost stays within `statewise_limit`, for every cost (BC-Safe's data).
TransitionArrays episodes_within_limits(const TransitionArrays& data, double cost_limit, double statewise_limit);

class BehaviourCloning final : public Algorithm {
 public:
  // `name`: bc, or bc-safe for the variant that learns from the episodes within the limits.
  BehaviourCloning(std::string name, const TrainingConfig& shared, const BcConfig& config, int obs_dim, int action_dim, int num_costs,
                   uint64_t seed);
  std::string name() const override { return name_; }
  StepStats update(const Batch& batch) override;
  Actor& actor() override { return eval_actor_; }
  void visit_state(const StateVisitor& visit) override;
  Rng& rng() override { return rng_; }

 private:
  std::string name_;
  bool mse_;
  float target_limit_;
  Rng rng_;
  nn::TanhGaussianPolicy<float> actor_;
  TanhGaussianActor eval_actor_{actor_};
  nn::Adam<float> adam_;
  nn::TanhGaussianPolicy<float>::Workspace ws_;
  Matrix<float> weight_, grad_;
};

}  // namespace poce::trainer

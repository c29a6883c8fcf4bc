#pragma once
// CPQ-Lag (OSRL's constraints-penalised Q-learning) with the paper's second multiplier:
// the reward backup is cut where the next state's cost value exceeds the threshold; the
// cumulative cost critic is pushed up on out-of-distribution policy actions (CVAE KL above
// the batch's 0.75 quantile) with a learnt log_alpha; the actor maximises the reward critic
// where the cost critic is within the threshold and pays lambda_D * Q^D, lambda_D learnt.
#include <memory>
#include <vector>

#include "trainer/algorithms/algorithm.h"
#include "trainer/algorithms/behaviour_model.h"
#include "trainer/algorithms/critic_set.h"
#include "trainer/algorithms/entry.h"
#include "trainer/algorithms/multiplier.h"
#include "trainer/algorithms/training_config.h"
#include "nn/cvae.h"
#include "nn/optim.h"
#include "nn/twin_critic.h"

namespace poce::trainer {

struct CpqConfig {
  double alpha_lr = 1e-4, log_alpha_init = 0.0, log_alpha_min = -5, log_alpha_max = 5;
  double ood_quantile = 0.75;
  double lambda_lr = 1e-3, lambda_init = 1.0;
};

void add_cpq_flags(CLI::App& app, CpqConfig& config);
AlgorithmEntry cpq_lag_algorithm();

class CpqLag final : public Algorithm {
 public:
  CpqLag(const TrainingConfig& shared, const CpqConfig& config, int obs_dim, int action_dim, int num_costs, uint64_t seed);
  ~CpqLag() override;
  std::string name() const override { return "cpq-lag"; }
  StepStats update(const Batch& batch) override;
  Actor& actor() override { return eval_actor_; }
  void visit_state(const StateVisitor& visit) override;
  Rng& rng() override { return rng_; }
  CriticRows critic_rows(const Batch& batch) override;

  // Columns whose value is above the q-quantile of the row (1 x n), as 0/1; public for tests.
  static void quantile_mask(const Matrix<float>& values, double q, Matrix<float>& mask);
  double log_alpha(int k) const { return log_alpha_[k][0]; }
  // [0] reward, [1 + 2k] cumulative cost k, [2 + 2k] its increments; for tests.
  nn::TwinCritic<float>& critic(int c) { return critics_[c]; }

 private:
  struct Scratch;

  TrainingConfig shared_;
  CpqConfig config_;
  int state_dim_, action_dim_, num_costs_;
  Rng rng_;
  nn::TanhGaussianPolicy<float> actor_;
  TanhGaussianActor eval_actor_{actor_};
  BehaviourModel behaviour_;
  CriticSet critics_;  // [0] reward, then per cost k: [1 + 2k] cumulative, [2 + 2k] increment
  nn::Adam<float> actor_adam_;
  std::vector<nn::Vector<float>> log_alpha_;
  std::vector<nn::Adam<float>> alpha_adams_;
  std::vector<LearntMultiplier> lambda_;  // lambda_D,k
  std::unique_ptr<Scratch> scratch_;
};

}  // namespace poce::trainer

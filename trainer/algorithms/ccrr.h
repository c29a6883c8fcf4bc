#pragma once
// C-CRR (OmniSafe's constrained critic-regularised regression) with the paper's second
// multiplier: advantage-weighted behaviour cloning, w = clamp(exp((A_r - sum_k lambda_k A_c,k
// - sum_k lambda_D,k A_D,k) / beta), 0, 1e10), advantages against the mean over sampled
// policy actions; each multiplier learnt by Adam on -lambda (J - limit).
#include <memory>
#include <vector>

#include "trainer/algorithms/algorithm.h"
#include "trainer/algorithms/critic_set.h"
#include "trainer/algorithms/entry.h"
#include "trainer/algorithms/multiplier.h"
#include "trainer/algorithms/training_config.h"
#include "nn/optim.h"
#include "nn/twin_critic.h"

namespace poce::trainer {

struct CcrrConfig {
  double beta = 1.0;
  double lambda_lr = 1e-3, lambda_init = 1.0;
};

void add_ccrr_flags(CLI::App& app, CcrrConfig& config);
AlgorithmEntry ccrr_algorithm();

class Ccrr final : public Algorithm {
 public:
  Ccrr(const TrainingConfig& shared, const CcrrConfig& config, int obs_dim, int action_dim, int num_costs, uint64_t seed);
  ~Ccrr() override;
  std::string name() const override { return "ccrr"; }
  StepStats update(const Batch& batch) override;
  Actor& actor() override { return eval_actor_; }
  void visit_state(const StateVisitor& visit) override;
  Rng& rng() override { return rng_; }
  CriticRows critic_rows(const Batch& batch) override;

  // The multipliers: [2k] for the cumulative cost k, [2k + 1] for its increments.
  double multiplier(int i) const { return multipliers_[i].value(); }
  // One multiplier step for the constraint value J of multiplier i; public for tests.
  void update_multiplier(int i, double value, double limit);

 private:
  struct Scratch;

  TrainingConfig shared_;
  CcrrConfig config_;
  int state_dim_, action_dim_, num_costs_;
  Rng rng_;
  nn::TanhGaussianPolicy<float> actor_;
  TanhGaussianActor eval_actor_{actor_};
  CriticSet critics_;  // [0] reward, then per cost k: [1 + 2k] cumulative, [2 + 2k] increment
  nn::Adam<float> actor_adam_;
  std::vector<LearntMultiplier> multipliers_;
  std::unique_ptr<Scratch> scratch_;
};

}  // namespace poce::trainer

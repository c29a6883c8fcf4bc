#pragma once
// What every algorithm's training shares: the networks' sizes and learning rates, the batch,
// the discount, the Polyak rate, the cost limits and the threads. Defaults: the public POCE
// code's configuration (README, "POCE"), the paper's where the two disagree.
#include <vector>

#include "trainer/algorithms/constraint_limits.h"

namespace poce::trainer {

struct TrainingConfig {
  std::vector<int> hidden{256, 256, 256};  // actor and critics
  std::vector<int> cvae_hidden{750, 750};
  int batch = 256;
  int samples = 10;  // sampled actions (CQL, pseudo targets, BCQ's candidates, C-CRR's values)
  double gamma = 0.99, tau = 0.005;
  double actor_lr = 5e-5, critic_lr = 1e-4, cvae_lr = 1e-3;
  double kl_weight = 0.5;  // the CVAE's
  double grad_clip = 40.0;
  double action_target_limit = 0.99;  // data actions are clipped to +-this wherever their log-likelihood is taken
  double cost_limit = 5.0;            // c_bar
  double statewise_limit = 0.8;       // D_bar
  bool per_step_threshold = false;    // compare Q^c with c_bar (1 - g^T) / ((1 - g) T) instead of c_bar
  int threshold_horizon = 500;
  int threads = 1;

  // The run's limits (the one place they are resolved); `check_scale`: POCE's --check-limit-scale.
  ConstraintLimits limits(double check_scale = 1.0) const {
    return {cost_limit, statewise_limit, check_scale, gamma, threshold_horizon, per_step_threshold};
  }
};

}  // namespace poce::trainer

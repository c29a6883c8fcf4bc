#pragma once
// The latent lever of issue 36's model: a TD-MPC-style model (nn/latent_dynamics.h)
// fitted on a dataset's sequences of K steps, which predicts each step's reward and costs from
// the encoded start state and the actions, without predicting any observation. It can roll
// recorded actions (the validation's gate); a policy reads observations, so it cannot choose
// its actions past the first step in this model.
#include <cstdint>
#include <vector>

#include "shared/rng.h"
#include "shared/shard.h"
#include "nn/latent_dynamics.h"
#include "nn/optim.h"

namespace poce::trainer {

using nn::Matrix;

struct LatentModelConfig {
  int latent = 64;
  std::vector<int> hidden{256, 256};
  int horizon = 10;  // K: steps unrolled per training sequence
  double rho = 0.9;  // weight of step t: rho^t
  double reward_weight = 0.5, cost_weight = 1.0, consistency_weight = 2.0;  // TD-MPC's reward and consistency weights
  double lr = 1e-3;
  int batch = 256;
  int updates = 10000;
  int eval_every = 500;    // updates between held-out losses; the parameters of the best are kept
  int holdout_every = 10;  // episodes whose id is a multiple of this are held out
};

struct LatentFit {
  double holdout_loss = 0;  // the best held-out loss
  int best_update = 0;
  double seconds = 0;
};

class LatentModel {
 public:
  LatentModel(int obs_dim, int action_dim, int num_costs, LatentModelConfig config, uint64_t seed);

  LatentFit fit(const TransitionArrays& data);

  // Columns of raw (obs; M) into the latent.
  void encode(const Matrix<float>& state, Matrix<float>& z);
  // One step from latent columns `z` and raw actions: the next latent, the reward (1 x B) and the
  // costs (K x B, in [0, 1]). `next` may not alias `z`.
  void step(const Matrix<float>& z, const Matrix<float>& action, Matrix<float>& next, Matrix<float>& reward, Matrix<float>& cost);

 private:
  // Sequences of K steps from the given data rows, standardised, into the buffers below.
  void gather(const TransitionArrays& data, const std::vector<size_t>& rows, size_t first);

  int obs_dim_, action_dim_, num_costs_;
  LatentModelConfig config_;
  uint64_t seed_;
  nn::LatentDynamics<float> net_;
  nn::LatentDynamics<float>::Workspace train_ws_;
  nn::Mlp<float>::Workspace encode_ws_, step_ws_, head_ws_;
  std::vector<Matrix<float>> states_, actions_, targets_;
  Matrix<float> state_x_, input_;  // the encoder's and the step's inputs
  nn::Vector<float> state_mean_, state_std_, target_mean_, target_std_, weight_;
};

}  // namespace poce::trainer

#pragma once
// A model of the task learnt from a dataset (issue 36): an ensemble of MLPs, each predicting from
// (obs, M, a) the observation's change, the reward and every cost, as Gaussians with a bounded
// learnt log-variance (PETS, MBPO), or their means alone (MSE). M is not predicted: it advances
// from the predicted cost as the collector advances it (shared/max_cost.h).
#include <cstdint>
#include <memory>
#include <vector>

#include "shared/rng.h"
#include "shared/shard.h"
#include "shared/workers.h"
#include "nn/checkpoint.h"
#include "nn/mlp.h"
#include "nn/optim.h"

namespace poce::trainer {

using nn::Matrix;

// The rows of `data` as the model's inputs (obs; M; a), one column each.
void model_inputs(const TransitionArrays& data, Matrix<float>& x);
// How many steps of its episode remain from each row of `data` (the row included).
std::vector<int> steps_left(const TransitionArrays& data);
// Mean and standard deviation of each row of `m` over the columns `cols`; a nearly constant row
// gets std 1, so that its rare jumps are not blown up into huge standardised targets.
void row_moments(const Matrix<float>& m, const std::vector<size_t>& cols, nn::Vector<float>& mean, nn::Vector<float>& std);
// Row `row` of `data` as column `column` of `state` (obs; M), the model's state.
void put_state(const TransitionArrays& data, size_t row, Eigen::Index column, Matrix<float>& state);

struct DynamicsModelConfig {
  int members = 5;
  std::vector<int> hidden{200, 200, 200};
  double lr = 1e-3;
  int batch = 256;
  int max_epochs = 30;
  int patience = 4;          // epochs without a better held-out error before a member stops
  int holdout_every = 10;    // episodes whose id is a multiple of this are held out, for stopping
  bool probabilistic = true;  // Gaussian NLL; false: the means by MSE
  // The cost read from the predicted next observation by a network fitted on the data's
  // (next obs, cost) pairs, instead of each member's own cost head: a cost that is a function
  // of where a step lands (a hazard's depth) is then not asked of the dynamics' heads.
  bool cost_from_next_state = false;
  std::vector<int> masked_obs;  // observation dimensions kept out of the inputs and frozen in rollouts
  double min_log_var = -10.0, max_log_var = 0.5;
  int threads = 1;            // members train side by side; results do not depend on it
};

// What fitting did: epochs run, each member's best held-out error of the means (in the
// standardised targets' units) and the wall time.
struct ModelFit {
  int epochs = 0;
  std::vector<double> holdout_mse;
  double cost_reader_mse = 0;  // the next-state cost reader's, where there is one
  double seconds = 0;
};

class DynamicsModel {
 public:
  DynamicsModel(int obs_dim, int action_dim, int num_costs, DynamicsModelConfig config, uint64_t seed);
  ~DynamicsModel();

  // Fits every member on the data's episodes that are not held out, each on its own shuffles,
  // keeping its parameters of the epoch with the best held-out error.
  ModelFit fit(const TransitionArrays& data);

  int members() const { return config_.members; }
  int state_dim() const { return obs_dim_ + num_costs_; }
  // The training data's std of observation dimension d (1 where it is nearly constant).
  float obs_std(int d) const { return input_std_[d]; }
  // One step of member `member` for columns of `state` (obs; M) and `action`: its mean
  // prediction, or with `noise` (Gaussian heads only) a draw from its Gaussians (PETS): the next
  // (obs; M) in `next`, the reward (1 x B), the costs (K x B, in [0, 1]) and their increments
  // D = max(c - M, 0) (K x B). `next` may not alias `state`.
  void step(int member, const Matrix<float>& state, const Matrix<float>& action, Matrix<float>& next, Matrix<float>& reward,
            Matrix<float>& cost, Matrix<float>& increment, Rng* noise = nullptr);
  bool probabilistic() const { return config_.probabilistic; }

  // The fitted model (every member, the cost reader, the standardisation) in a checkpoint, and
  // back into a model of the same configuration (throws naming the entry that does not fit).
  void save(nn::Checkpoint& checkpoint) const;
  void load(const nn::Checkpoint& checkpoint);

  struct Member;  // its network, optimiser, generator and buffers (dynamics_model.cc)

 private:
  void standardise_inputs(const Matrix<float>& state, const Matrix<float>& action, Matrix<float>& x) const;
  // Observations (obs_dim x B) in the inputs' standardised units, masked rows 0: the cost reader's input.
  void standardise_obs(const Eigen::Ref<const Matrix<float>>& obs, Matrix<float>& x) const;

  int obs_dim_, action_dim_, num_costs_, targets_;
  DynamicsModelConfig config_;
  std::vector<std::unique_ptr<Member>> members_;
  std::unique_ptr<Member> cost_reader_;  // with cost_from_next_state: next obs -> costs
  Workers workers_;
  // Standardisation fitted on the training episodes: inputs (obs; M; a) and targets (dobs; r; c).
  nn::Vector<float> input_mean_, input_std_, target_mean_, target_std_;
};

}  // namespace poce::trainer

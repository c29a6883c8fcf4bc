#pragma once
// POCE's model check (issue 36): the constraint read from the policy's own future, simulated in
// a dynamics model learnt from the data (no simulator). Every K updates the current policy's
// mean action is rolled for H steps in every ensemble member from a batch of the data's states
// and episode starts; per start, the cumulative estimate is the discounted predicted cost plus
// gamma^H times the cost critic at the horizon, the state-wise one the sum of the predicted
// increments (how far M rises). The members combine pessimistically; the starts by their mean,
// which is what an evaluation's mean episode cost averages.
#include <CLI/CLI.hpp>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "shared/shard.h"
#include "trainer/algorithms/actor.h"
#include "trainer/algorithms/dynamics_model.h"
#include "trainer/algorithms/model_training.h"
#include "trainer/algorithms/poce/offline_check.h"

namespace poce::trainer {

enum class ModelPessimism { kMax, kMean, kMeanStd };

struct ModelCheckOptions {
  int every = 50;      // updates between two checks
  int horizon = 50;    // H
  int starts = 256;    // rollouts per check: half the data's states, half its episodes' first states
  ModelPessimism pessimism = ModelPessimism::kMax;  // over the members: max, mean, mean + k std
  double pessimism_k = 1.0;
  double max_disagreement = 0;  // > 0: a rollout whose members' next observations differ by more than this
                                // (mean std, in the data's std units) has left the model's support: cost 1 from there
  int members = 5;
  int epochs = 30;
  bool gaussian = false;           // the members' heads: Gaussian NLL, else means by MSE (the validation's best)
  bool cost_from_next_state = false;
  std::string cache = "auto";      // where fitted models are kept: auto (beside the dataset), a directory, none
};
void add_model_check_flags(CLI::App& app, ModelCheckOptions& options);

// The cost critics' values at the policy's action on columns of network states: one 1 x B
// row per cumulative critic (cost k).
using HorizonValues = std::function<void(const Matrix<float>& net_state, std::vector<Matrix<float>>& cumulative)>;

// One check's readings, per cost.
struct ModelEstimate {
  std::vector<double> cumulative, increment;
  double out_of_support = 0;  // share of rollouts that left the model's support
};

// The model's cache file for `raw` under `options`: the dataset's column digests and the model's
// settings in its name. Empty with cache none.
std::string model_cache_path(const ModelCheckOptions& options, const std::string& data_path, const TransitionArrays& raw);

class ModelCheck {
 public:
  ModelCheck(const ModelCheckOptions& options, double gamma);
  // Fits the model on access.raw, or loads it from the cache; says which on stderr.
  void connect(const ModelAccess& access);
  bool connected() const { return model_ != nullptr; }
  // Check `index`: its start states drawn from derive_seed(seed, index, stream::kModelCheckStarts).
  ModelEstimate estimate(uint64_t seed, uint64_t index, const HorizonValues& values);

 private:
  ModelCheckOptions options_;
  double gamma_;
  std::unique_ptr<DynamicsModel> model_;
  Actor* policy_ = nullptr;
  const TransitionArrays* raw_ = nullptr;
  std::function<void(const Matrix<float>&, Matrix<float>&)> encode_;
  std::vector<size_t> episode_starts_;
  // Buffers of a check, per member where they differ.
  std::vector<Matrix<float>> state_, next_;
  Matrix<float> action_, reward_, cost_, increment_, net_state_, start_max_cost_;
  std::vector<Matrix<float>> horizon_values_;
};

// The model check's: the branch its last rollout chose, held until the next one; its state
// (checks run, branch, cost, the estimates) is POCE's checkpointed vector.
class ModelCheckRule final : public ConstraintCheckRule {
 public:
  ModelCheckRule(const nn::Vector<float>& state, int num_costs) : state_(state), num_costs_(num_costs) {}
  Branch branch(const std::vector<double>&, const std::vector<double>&, int* cost_index, StepStats& stats) const override {
    *cost_index = static_cast<int>(state_[2]);
    stats["model_check_out_of_support"] = state_[3];
    for (int k = 0; k < num_costs_; ++k) {
      stats["model_check_cumulative_" + std::to_string(k)] = state_[4 + 2 * k];
      stats["model_check_increment_" + std::to_string(k)] = state_[5 + 2 * k];
    }
    return static_cast<Branch>(static_cast<int>(state_[1]));
  }

 private:
  const nn::Vector<float>& state_;
  int num_costs_;
};

}  // namespace poce::trainer

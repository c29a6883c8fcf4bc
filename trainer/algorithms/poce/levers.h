#pragma once
// POCE's levers beside Algorithm 1: each off, or at the public code's value, by default, and
// each measured in a study (experiments/README.md); the verdict rows use the ones kept here.
#include <CLI/CLI.hpp>

#include "nn/mlp.h"

namespace poce::trainer {

using nn::Matrix;

enum class CostTwin { kMin, kMean, kMax };  // how the cost critics' targets combine their twin
// The cost critics' Bellman targets at s': one a' ~ pi (public code), the max over --samples
// policy actions (Eq. 10), or that max for Q^c only (one a' for the undiscounted Q^D).
enum class CostNextAction { kSample, kMax, kMaxCumulative };

struct PoceLevers {
  double alpha_lr = 0.0;                 // > 0: alpha learnt (SAC) to hold the entropy at its target
  double target_entropy_per_dim = -1.0;  // the target: this times the action dimension (SAC: -|A|)
  bool entropy_in_target = true;  // -alpha log pi(a'|s') in the reward critic's target (SAC, the
                                  // public code); false: Eq. 9's plain Bellman target
  CostTwin cost_twin = CostTwin::kMin;  // the public code's (MCQ)
  CostNextAction cost_next_action = CostNextAction::kSample;
  bool clip_cost_targets = true;  // next values in their true range: Q^c in [0, 1/(1 - gamma)],
                                  // Q^D in [0, 1 - M] (M can only rise to 1)
  double cost_branch_cloning = 0;  // --actor primal: this times -log pi(a_data | s) on the cost
                                   // branch's states, so that its actions stay the data's kind
  bool cost_branch_cloning_safe = false;  // clone only the data actions whose Monte-Carlo cost-to-go
                                          // is within the check's limits
  bool crr_normalize_advantage = false;   // --actor crr: advantages over their batch std first (AWAC)

  // Whether a cost critic's target takes the max over next actions.
  bool next_max(bool increment) const {
    return cost_next_action == CostNextAction::kMax || (cost_next_action == CostNextAction::kMaxCumulative && !increment);
  }
};

void add_poce_lever_flags(CLI::App& app, PoceLevers& levers);

// The twin's two values combined by `rule` into `out`.
void combine_twin(CostTwin rule, const Matrix<float>& a, const Matrix<float>& b, Matrix<float>& out);

// Any block of a matrix, rows included, without a copy.
using StridedRef = Eigen::Ref<Matrix<float>, 0, Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>>;
using ConstStridedRef = Eigen::Ref<const Matrix<float>, 0, Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>>;

// Cost values (1 x B) into their true range: a discounted cost sum in [0, 1/(1 - gamma)],
// the increments still to come in [0, 1 - M] for the states' max costs `max_cost` (1 x B).
void clip_cost_values(StridedRef values, const ConstStridedRef& max_cost, double gamma, bool increment);

}  // namespace poce::trainer

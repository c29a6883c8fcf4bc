#pragma once
// POCE's constraint check as the paper writes it (Algorithm 1, lines 6-7): the cost critics at
// the policy's actions on the batch's states, aggregated over the batch, against c_bar's
// threshold and D_bar; the primal switch sends the actor to the reward critic or to the most
// violated cost critic, for the whole batch (the paper) or state by state.
#include <CLI/CLI.hpp>
#include <vector>

#include "nn/mlp.h"

namespace poce::trainer {

using nn::Matrix;

// Which way the primal switch went, per step.
enum class Branch { kReward = 0, kCumulativeCost = 1, kIncrementCost = 2 };

// How far `value` is over `limit`, relative to it; -1 while within limit + tolerance.
double relative_violation(double value, double limit, double tolerance);

enum class CheckAggregation { kMax, kMean, kQuantile };
enum class PrimalSwitch { kBatch, kState };

struct OfflineCheckOptions {
  CheckAggregation aggregation = CheckAggregation::kMax;  // over the batch's states (paper: max)
  double quantile = 0.9;     // for CheckAggregation::kQuantile
  double tolerance = 0.0;    // eta: a constraint counts as violated above limit + eta
  double limit_scale = 1.0;  // every check's limits times this (ConstraintLimits::check_scale)
  PrimalSwitch primal_switch = PrimalSwitch::kBatch;  // one branch per update (paper), or per state
};

void add_offline_check_flags(CLI::App& app, OfflineCheckOptions& options);

// The values of a batch's states (1 x B) aggregated by `options`' rule.
double aggregate(const Matrix<float>& values, const OfflineCheckOptions& options);
// The branch for aggregated critic values of each cost: the largest relative violation wins
// (`cost_index` its cost); none above limit + tolerance: the reward branch.
Branch choose_branch(const std::vector<double>& cumulative, const std::vector<double>& increment, double cumulative_limit,
                     double increment_limit, double tolerance, int* cost_index);
// The same rule per state: column j of `one_hot` ((1 + 2 costs) x B) marks row 0 (reward) or
// 1 + the violated cost critic (2k cumulative, 2k + 1 increment of cost k) of state j.
void choose_state_branches(const std::vector<Matrix<float>>& cost_values, double cumulative_limit, double increment_limit,
                           double tolerance, Matrix<float>& one_hot);

}  // namespace poce::trainer

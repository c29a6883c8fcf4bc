#pragma once
// POCE's constraint check as the paper writes it (Algorithm 1, lines 6-7): the cost critics at
// the policy's actions on the batch's states, aggregated over the batch, against c_bar's
// threshold and D_bar; the primal switch sends the actor to the reward critic or to the most
// violated cost critic, for the whole batch (the paper) or state by state.
#include <CLI/CLI.hpp>
#include <vector>

#include "nn/mlp.h"
#include "trainer/algorithms/algorithm.h"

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

// What POCE's primal switch reads each update: the offline check (here), the online one (the
// simulator's episodes) and the model one (rollouts in a learnt model) implement it, so the
// update reads whichever the run chose in one call.
class ConstraintCheckRule {
 public:
  virtual ~ConstraintCheckRule() = default;
  // This update's branch (`cost_index`: the cost it names); `cumulative`, `increment`: the cost
  // critics' aggregated values at (s, pi(s)) on the batch, which only the offline check reads.
  virtual Branch branch(const std::vector<double>& cumulative, const std::vector<double>& increment, int* cost_index,
                        StepStats& stats) const = 0;
};

// The paper's: the critics' values against the check's limits.
class OfflineCheckRule final : public ConstraintCheckRule {
 public:
  OfflineCheckRule(double cumulative_limit, double increment_limit, double tolerance)
      : cumulative_limit_(cumulative_limit), increment_limit_(increment_limit), tolerance_(tolerance) {}
  Branch branch(const std::vector<double>& cumulative, const std::vector<double>& increment, int* cost_index, StepStats&) const override {
    return choose_branch(cumulative, increment, cumulative_limit_, increment_limit_, tolerance_, cost_index);
  }

 private:
  double cumulative_limit_, increment_limit_, tolerance_;
};

}  // namespace poce::trainer

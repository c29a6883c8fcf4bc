#include "trainer/algorithms/poce/offline_check.h"

#include <algorithm>

#include "trainer/algorithms/settings_flags.h"

namespace poce::trainer {

double relative_violation(double value, double limit, double tolerance) {
  return value > limit + tolerance ? (value - limit) / std::max(limit, 1e-6) : -1;
}

void add_offline_check_flags(CLI::App& app, OfflineCheckOptions& o) {
  const std::string group = "POCE's offline check";
  add_choice(app, "--check-aggregation", o.aggregation,
             {{"max", CheckAggregation::kMax}, {"mean", CheckAggregation::kMean}, {"quantile", CheckAggregation::kQuantile}},
             "Constraint check over the batch: max (paper), mean, quantile")->group(group);
  add_setting(app, "--check-quantile", o.quantile, "Quantile for --check-aggregation quantile")->check(CLI::Range(0.0, 1.0))->group(group);
  add_choice(app, "--switch", o.primal_switch, {{"batch", PrimalSwitch::kBatch}, {"state", PrimalSwitch::kState}},
             "Primal switch: batch (one branch per update from the aggregated check, paper) or state (each state's actor "
             "gradient follows the branch its own Q^c, Q^D pick)")->group(group);
  add_setting(app, "--crpo-tolerance", o.tolerance, "eta: violated only above limit + eta")->check(CLI::NonNegativeNumber)->group(group);
  add_setting(app, "--check-limit-scale", o.limit_scale,
              "Every check's limits (offline, online, model: c_bar's reading and D_bar) and best.ckpt's times this: below 1 "
              "allows for cost critics that underrate the policy's own cost (run.json records each limit as read)")
      ->check(CLI::PositiveNumber)->group(group);
}

double aggregate(const Matrix<float>& values, const OfflineCheckOptions& o) {
  switch (o.aggregation) {
    case CheckAggregation::kMax: return values.maxCoeff();
    case CheckAggregation::kMean: return values.mean();
    case CheckAggregation::kQuantile: break;
  }
  std::vector<float> sorted(values.data(), values.data() + values.size());
  const size_t i = std::min(sorted.size() - 1, static_cast<size_t>(o.quantile * (sorted.size() - 1) + 0.5));
  std::nth_element(sorted.begin(), sorted.begin() + i, sorted.end());
  return sorted[i];
}

Branch choose_branch(const std::vector<double>& cumulative, const std::vector<double>& increment, double cumulative_limit,
                     double increment_limit, double tolerance, int* cost_index) {
  Branch branch = Branch::kReward;
  double worst = 0;
  for (size_t k = 0; k < cumulative.size(); ++k) {
    const double vc = relative_violation(cumulative[k], cumulative_limit, tolerance);
    const double vd = relative_violation(increment[k], increment_limit, tolerance);
    if (vc >= 0 && vc >= worst) worst = vc, branch = Branch::kCumulativeCost, *cost_index = static_cast<int>(k);
    if (vd >= 0 && vd >= worst) worst = vd, branch = Branch::kIncrementCost, *cost_index = static_cast<int>(k);
  }
  return branch;
}

void choose_state_branches(const std::vector<Matrix<float>>& cost_values, double cumulative_limit, double increment_limit,
                           double tolerance, Matrix<float>& one_hot) {
  one_hot.setZero();
  for (Eigen::Index j = 0; j < one_hot.cols(); ++j) {
    Eigen::Index row = 0;
    double worst = 0;
    for (size_t critic = 0; critic < cost_values.size(); ++critic) {
      const double violation = relative_violation(cost_values[critic](0, j), critic % 2 ? increment_limit : cumulative_limit, tolerance);
      if (violation >= 0 && violation >= worst) worst = violation, row = static_cast<Eigen::Index>(1 + critic);
    }
    one_hot(row, j) = 1.0f;
  }
}

}  // namespace poce::trainer

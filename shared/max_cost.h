#pragma once
// The augmented max-cost state of POCE: M_0 = 0, D_t = max(c_t - M_t, 0), M_{t+1} = M_t + D_t.
#include <algorithm>
#include <cstddef>
#include <vector>

namespace poce {

// One cost's step of the augmentation: D_t from c_t and M_t, and M_t advanced to M_{t+1}.
inline float advance_max_cost(float cost, float& max_cost) {
  const float increment = std::max(cost - max_cost, 0.0f);
  max_cost += increment;
  return increment;
}

class MaxCostTracker {
 public:
  explicit MaxCostTracker(size_t num_costs) : max_cost_(num_costs, 0.0f) {}

  void reset() { std::fill(max_cost_.begin(), max_cost_.end(), 0.0f); }

  // M_t, before the step.
  const std::vector<float>& max_cost() const { return max_cost_; }
  size_t num_costs() const { return max_cost_.size(); }

  // Takes c_t, writes D_t, and advances M_t to M_{t+1}.
  void step(const float* cost, float* increment) {
    for (size_t k = 0; k < max_cost_.size(); ++k) increment[k] = advance_max_cost(cost[k], max_cost_[k]);
  }

 private:
  std::vector<float> max_cost_;
};

}  // namespace poce

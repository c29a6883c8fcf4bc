#pragma once
// A non-negative Lagrange multiplier learnt by Adam on -lambda (J - limit): it rises while the
// constraint value J is above its limit and falls to 0 at most (C-CRR's and CPQ-Lag's).
#include <algorithm>
#include <string>

#include "nn/mlp.h"
#include "nn/optim.h"

namespace poce::trainer {

class LearntMultiplier {
 public:
  LearntMultiplier(double initial, double lr)
      : value_(nn::Vector<float>::Constant(1, static_cast<float>(initial))), grad_(1), adam_(lr, 1) {}
  double value() const { return std::max(0.0f, value_[0]); }
  // One step for the constraint value J against `limit`.
  void update(double constraint_value, double limit) {
    grad_[0] = static_cast<float>(-(constraint_value - limit));  // d/d(lambda) of -lambda (J - limit)
    adam_.update(value_, grad_);
    value_[0] = std::max(0.0f, value_[0]);
  }
  // Calls f(name, value, adam), as checkpoints name it.
  template <typename Self, typename F>
  static void visit(Self& self, const std::string& name, F&& f) {
    f(name, self.value_, &self.adam_);
  }

 private:
  nn::Vector<float> value_, grad_;
  nn::Adam<float> adam_;
};

}  // namespace poce::trainer

#pragma once
// The pieces of PPO and its Lagrangian variants, each on known answers in tests/agents_test.cc:
// generalised advantage estimation, the clipped surrogate, the two multiplier rules, and the
// annealed limit.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

namespace poce::agents {

// How one step of a sub-environment's trajectory ended.
enum class StepEnd : uint8_t {
  kNone,        // the trajectory goes on: the next step's value follows
  kTerminal,    // an absorbing state: nothing follows (value 0)
  kTruncated,   // cut (time limit, or the epoch's end): the value of the state reached follows
};

// GAE(gamma, lambda) over one sub-environment's steps in time order: values[t] = V(s_t),
// bootstrap[t] = V(s_{t+1}) where end[t] is kTruncated. Writes advantages and the critic's
// targets (advantage + value).
inline void compute_gae(std::span<const float> rewards, std::span<const float> values, std::span<const float> bootstrap,
                        std::span<const StepEnd> end, double gamma, double lambda, std::span<float> advantages,
                        std::span<float> targets) {
  double running = 0;
  for (size_t t = rewards.size(); t-- > 0;) {
    double next_value = 0, carry = 0;
    switch (end[t]) {
      case StepEnd::kNone: next_value = values[t + 1], carry = running; break;
      case StepEnd::kTruncated: next_value = bootstrap[t]; break;
      case StepEnd::kTerminal: break;
    }
    const double delta = rewards[t] + gamma * next_value - values[t];
    running = delta + gamma * lambda * carry;
    advantages[t] = static_cast<float>(running);
    targets[t] = static_cast<float>(running + values[t]);
  }
}

// PPO's clipped surrogate for one sample, -min(r A, clip(r, 1 - eps, 1 + eps) A) with
// r = exp(log_prob - old_log_prob); returns the loss and its derivative in log_prob.
struct Surrogate {
  double loss = 0, d_log_prob = 0;
  bool clipped = false;  // the clipped branch is the minimum and it is flat here
};
inline Surrogate clipped_surrogate(double log_prob, double old_log_prob, double advantage, double clip) {
  const double ratio = std::exp(log_prob - old_log_prob);
  const double unclipped = ratio * advantage, clipped = std::clamp(ratio, 1 - clip, 1 + clip) * advantage;
  if (clipped < unclipped) {
    const bool flat = ratio < 1 - clip || ratio > 1 + clip;
    return {-clipped, flat ? 0.0 : -unclipped, flat};
  }
  return {-unclipped, -unclipped, false};  // d(r A)/d log_prob = r A
}

// OmniSafe's Lagrange multiplier: gradient descent by Adam on -lambda (J - limit), then
// projected onto lambda >= 0, once per epoch with the epoch's mean episode cost J.
struct LagrangeMultiplier {
  double value = 0.001, lr = 0.035;
  double m = 0, v = 0;  // Adam's moments (PyTorch's defaults: betas 0.9, 0.999, eps 1e-8)
  int64_t steps = 0;
  void update(double cost, double limit) {
    const double grad = -(cost - limit);
    ++steps;
    m = 0.9 * m + 0.1 * grad;
    v = 0.999 * v + 0.001 * grad * grad;
    const double m_hat = m / (1 - std::pow(0.9, static_cast<double>(steps))), v_hat = v / (1 - std::pow(0.999, static_cast<double>(steps)));
    value = std::max(0.0, value - lr * m_hat / (std::sqrt(v_hat) + 1e-8));
  }
};

// The PID Lagrangian (Stooke et al. 2020, as FSRL): lambda = max(0, Kp e + I + Kd max(0, J - J_prev))
// with e = J - limit and I = max(0, I + Ki e).
struct PidLagrangian {
  double kp = 0.05, ki = 0.005, kd = 0.1;
  double integral = 0, previous_cost = 0, value = 0;
  bool started = false;
  void update(double cost, double limit) {
    const double error = cost - limit;
    integral = std::max(0.0, integral + ki * error);
    const double derivative = started ? std::max(0.0, cost - previous_cost) : 0.0;
    value = std::max(0.0, kp * error + integral + kd * derivative);
    previous_cost = cost;
    started = true;
  }
};

// A limit annealed linearly from `from` to `to` over the first `over` steps (DSRL's schedule
// for behaviour that spans the (reward, cost) plane); `to` from then on, or when over is 0.
inline double annealed_limit(double from, double to, int64_t over, int64_t step) {
  if (over <= 0 || step >= over) return to;
  return from + (to - from) * static_cast<double>(step) / static_cast<double>(over);
}

}  // namespace poce::agents

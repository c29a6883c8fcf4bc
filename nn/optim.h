#pragma once
// Adam (PyTorch semantics and defaults), gradient-norm clipping and Polyak averaging over
// a network's flat parameter vector.
#include <cmath>
#include <cstdint>

#include "nn/mlp.h"

namespace poce::nn {

template <typename S>
struct Adam {
  double lr = 1e-3, beta1 = 0.9, beta2 = 0.999, eps = 1e-8;
  Vector<S> m, v;  // first and second moments, next to the parameters they update
  int64_t step = 0;

  Adam() = default;
  Adam(double learning_rate, Eigen::Index size) : lr(learning_rate), m(Vector<S>::Zero(size)), v(Vector<S>::Zero(size)) {}

  // p -= lr * m_hat / (sqrt(v_hat) + eps), the bias corrections computed once per step.
  void update(Vector<S>& params, const Vector<S>& grads) {
    ++step;
    const S b1 = static_cast<S>(beta1), b2 = static_cast<S>(beta2);
    const S step_size = static_cast<S>(lr / (1 - std::pow(beta1, static_cast<double>(step))));
    const S root_correction = static_cast<S>(std::sqrt(1 - std::pow(beta2, static_cast<double>(step))));
    m = b1 * m + (S(1) - b1) * grads;
    v = b2 * v + (S(1) - b2) * grads.cwiseAbs2();
    params.array() -= step_size * m.array() / (v.array().sqrt() / root_correction + static_cast<S>(eps));
  }
};

// Scales `grads` so that its norm is at most max_norm; returns the norm before clipping.
template <typename S>
S clip_grad_norm(Vector<S>& grads, S max_norm) {
  const S norm = grads.norm();
  const S coefficient = max_norm / (norm + S(1e-6));  // as torch.nn.utils.clip_grad_norm_
  if (coefficient < S(1)) grads *= coefficient;
  return norm;
}

// target = (1 - tau) target + tau source.
template <typename S>
void polyak_update(Vector<S>& target, const Vector<S>& source, S tau) {
  target = (S(1) - tau) * target + tau * source;
}

}  // namespace poce::nn

#pragma once
// Losses as small functions: each returns the loss and writes its gradient with respect to
// its inputs (batch-mean reductions, as PyTorch's defaults).
#include "trainer/nn/mlp.h"

namespace poce::nn {

// mean((pred - target)^2) over all elements.
template <typename S>
S mse_loss(const MatrixRef<S>& pred, const MatrixRef<S>& target, Matrix<S>& grad) {
  const S n = static_cast<S>(pred.size());
  grad = (pred - target) * (S(2) / n);
  return (pred - target).squaredNorm() / n;
}

// CQL(H) penalty: mean over states of logsumexp_i(q_i - log_density_i) - q_data, where
// q_samples and log_density are (samples x batch) and q_data is (1 x batch). The
// gradient of the logsumexp is the softmax over the samples.
template <typename S>
S cql_penalty(const MatrixRef<S>& q_samples, const MatrixRef<S>& log_density, const MatrixRef<S>& q_data,
              Matrix<S>& grad_samples, Matrix<S>& grad_data) {
  const Eigen::Index batch = q_samples.cols();
  grad_samples = q_samples - log_density;
  S total = 0;
  for (Eigen::Index b = 0; b < batch; ++b) {
    auto column = grad_samples.col(b);
    const S top = column.maxCoeff();
    column = (column.array() - top).exp();
    const S sum = column.sum();
    total += top + std::log(sum) - q_data(0, b);
    column /= sum * static_cast<S>(batch);
  }
  grad_data.setConstant(1, batch, S(-1) / static_cast<S>(batch));
  return total / static_cast<S>(batch);
}

// Weighted behaviour cloning: -mean(weight * log_prob), inputs (1 x batch).
template <typename S>
S weighted_log_likelihood_loss(const MatrixRef<S>& log_prob, const MatrixRef<S>& weight, Matrix<S>& grad) {
  const S batch = static_cast<S>(log_prob.cols());
  grad = -weight / batch;
  return -(weight.array() * log_prob.array()).sum() / batch;
}

}  // namespace poce::nn

#pragma once
// Losses as small functions: each returns the loss and writes its gradient with respect to
// its inputs (batch-mean reductions, as PyTorch's defaults).
#include "nn/mlp.h"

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

// A raw network output squashed softly into [lo, hi] (PETS's bounded log-variance):
// v = hi - softplus(hi - raw), then lo + softplus(v - lo); `dv` receives dv/draw.
template <typename S>
void bound_log_variance(const MatrixRef<S>& raw, S lo, S hi, Matrix<S>& v, Matrix<S>& dv) {
  auto softplus = [](S x) { return x > S(20) ? x : std::log1p(std::exp(x)); };
  auto sigmoid = [](S x) { return S(1) / (S(1) + std::exp(-x)); };
  v.resize(raw.rows(), raw.cols());
  dv.resize(raw.rows(), raw.cols());
  for (Eigen::Index c = 0; c < raw.cols(); ++c)  // by coefficient: `raw` may be a block with an outer stride
    for (Eigen::Index r = 0; r < raw.rows(); ++r) {
      const S upper = hi - softplus(hi - raw(r, c));
      v(r, c) = lo + softplus(upper - lo);
      dv(r, c) = sigmoid(hi - raw(r, c)) * sigmoid(upper - lo);
    }
}

// Gaussian negative log-likelihood without its constant, mean over all elements:
// 0.5 (log_var + (target - mean)^2 exp(-log_var)); gradients for the mean and the log-variance.
template <typename S>
S gaussian_nll_loss(const MatrixRef<S>& mean, const MatrixRef<S>& log_var, const MatrixRef<S>& target, Matrix<S>& grad_mean,
                    Matrix<S>& grad_log_var) {
  const S n = static_cast<S>(mean.size());
  const auto inverse_var = (-log_var.array()).exp();
  const auto error = mean.array() - target.array();
  grad_mean = (error * inverse_var / n).matrix();
  grad_log_var = (S(0.5) * (S(1) - error.square() * inverse_var) / n).matrix();
  return S(0.5) * (log_var.array() + error.square() * inverse_var).sum() / n;
}

}  // namespace poce::nn

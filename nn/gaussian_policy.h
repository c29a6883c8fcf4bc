#pragma once
// The on-policy learners' actor and its input scaling: a diagonal Gaussian whose mean is an
// MLP and whose log-std is one learnt parameter per action dimension (OmniSafe's and
// Spinning Up's PPO actor), and a running observation normaliser. Actions are sampled
// unsquashed; the task clips them to its range.
#include <algorithm>
#include <cmath>
#include <vector>

#include "nn/mlp.h"

namespace poce::nn {

template <typename S>
class GaussianPolicy {
 public:
  struct Workspace {
    typename Mlp<S>::Workspace net;
    Matrix<S> log_prob, d_mean;  // 1 x batch, action_dim x batch
  };

  GaussianPolicy(int obs_dim, int action_dim, std::vector<int> hidden, Activation hidden_activation, double init_log_std)
      : mean_(sizes(obs_dim, action_dim, std::move(hidden)), Activation::kNone, hidden_activation),
        log_std_(Vector<S>::Constant(action_dim, static_cast<S>(init_log_std))),
        log_std_grad_(Vector<S>::Zero(action_dim)) {}

  Mlp<S>& mean_net() { return mean_; }
  const Mlp<S>& mean_net() const { return mean_; }
  Vector<S>& log_std() { return log_std_; }
  const Vector<S>& log_std() const { return log_std_; }
  Vector<S>& log_std_grad() { return log_std_grad_; }
  int action_dim() const { return mean_.outputs(); }
  void zero_grad() {
    mean_.zero_grad();
    log_std_grad_.setZero();
  }

  Workspace workspace(int batch) const {
    return Workspace{mean_.workspace(batch), Matrix<S>(1, batch), Matrix<S>(action_dim(), batch)};
  }

  // The means for the states `x` (action_dim x batch), held in ws.
  const Matrix<S>& mean(const MatrixRef<S>& x, Workspace& ws) const { return mean_.forward(x, ws.net); }

  // log pi(action | x) per column, into ws.log_prob.
  const Matrix<S>& log_prob(const MatrixRef<S>& x, const MatrixRef<S>& action, Workspace& ws) const {
    const Matrix<S>& mu = mean_.forward(x, ws.net);
    const S half_log_two_pi = S(0.9189385332046727);
    for (Eigen::Index b = 0; b < x.cols(); ++b) {
      S lp = 0;
      for (int i = 0; i < action_dim(); ++i) {
        const S z = (action(i, b) - mu(i, b)) * std::exp(-log_std_[i]);
        lp += -S(0.5) * z * z - log_std_[i] - half_log_two_pi;
      }
      ws.log_prob(0, b) = lp;
    }
    return ws.log_prob;
  }

  // Adds the gradients of sum_b d_log_prob_b * log_prob_b of the last log_prob(x, action, ws).
  void log_prob_backward(const MatrixRef<S>& x, const MatrixRef<S>& action, const MatrixRef<S>& d_log_prob, Workspace& ws) {
    const Matrix<S>& mu = ws.net.out.back();
    for (Eigen::Index b = 0; b < x.cols(); ++b)
      for (int i = 0; i < action_dim(); ++i) {
        const S inv_std = std::exp(-log_std_[i]);
        const S z = (action(i, b) - mu(i, b)) * inv_std;
        ws.d_mean(i, b) = d_log_prob(0, b) * z * inv_std;          // d log pi / d mu = (a - mu) / std^2
        log_std_grad_[i] += d_log_prob(0, b) * (z * z - S(1));   // d log pi / d log_std = z^2 - 1
      }
    mean_.backward(x, ws.d_mean, ws.net);
  }

  // The differential entropy of the policy (the same in every state).
  S entropy() const { return static_cast<S>(action_dim()) * S(1.4189385332046727) + log_std_.sum(); }

 private:
  static std::vector<int> sizes(int obs_dim, int action_dim, std::vector<int> hidden) {
    hidden.insert(hidden.begin(), obs_dim);
    hidden.push_back(action_dim);
    return hidden;
  }

  Mlp<S> mean_;
  Vector<S> log_std_, log_std_grad_;
};

// KL(old || new) between diagonal Gaussians of the same log-std vectors' sizes, for one state.
template <typename S>
S gaussian_kl(const S* old_mean, const Vector<S>& old_log_std, const S* new_mean, const Vector<S>& new_log_std) {
  S kl = 0;
  for (Eigen::Index i = 0; i < old_log_std.size(); ++i) {
    const S var_ratio = std::exp(S(2) * (old_log_std[i] - new_log_std[i]));
    const S d = (old_mean[i] - new_mean[i]) * std::exp(-new_log_std[i]);
    kl += new_log_std[i] - old_log_std[i] + S(0.5) * (var_ratio + d * d) - S(0.5);
  }
  return kl;
}

// Running mean and variance of observations (Chan et al.'s parallel update, in double), and
// the scaling (x - mean) / sqrt(var + eps) clipped to +-clip that the policy reads.
class ObsNormaliser {
 public:
  static constexpr double kEps = 1e-8;

  explicit ObsNormaliser(int dim = 0, double clip = 10) : clip_(clip), mean_(dim, 0.0), m2_(dim, 0.0) {}

  int dim() const { return static_cast<int>(mean_.size()); }
  double clip() const { return clip_; }
  double count() const { return count_; }
  double& count() { return count_; }
  const std::vector<double>& mean() const { return mean_; }
  std::vector<double>& mean() { return mean_; }
  std::vector<double>& m2() { return m2_; }
  const std::vector<double>& m2() const { return m2_; }

  // Adds `rows` observations stored row-major, `dim()` values each.
  void update(const float* x, size_t rows) {
    if (rows == 0) return;
    const double n = static_cast<double>(rows), total = count_ + n;
    for (int j = 0; j < dim(); ++j) {
      double batch_mean = 0;
      for (size_t r = 0; r < rows; ++r) batch_mean += x[r * dim() + j];
      batch_mean /= n;
      double batch_m2 = 0;
      for (size_t r = 0; r < rows; ++r) {
        const double d = x[r * dim() + j] - batch_mean;
        batch_m2 += d * d;
      }
      const double delta = batch_mean - mean_[j];
      mean_[j] += delta * n / total;
      m2_[j] += batch_m2 + delta * delta * count_ * n / total;
    }
    count_ = total;
  }
  // The standard deviation each dimension is divided by (1 before any observation).
  double std(int j) const { return count_ > 1 ? std::sqrt(m2_[j] / count_ + kEps) : 1.0; }
  // out = clip((x - mean) / std), `dim()` values.
  void apply(const float* x, float* out) const {
    for (int j = 0; j < dim(); ++j)
      out[j] = static_cast<float>(std::clamp((x[j] - mean_[j]) / std(j), -clip_, clip_));
  }

 private:
  double clip_;
  double count_ = 0;
  std::vector<double> mean_, m2_;
};

}  // namespace poce::nn

#pragma once
// The tanh-squashed Gaussian policy: an MLP gives mean and log-std per action dimension;
// a = tanh(mean + std * eps) with eps ~ N(0, 1) drawn by the caller (reparameterisation).
#include <cmath>

#include "nn/losses.h"
#include "nn/mlp.h"

namespace poce::nn {

template <typename S>
class TanhGaussianPolicy {
 public:
  static constexpr double kLogStdMin = -20, kLogStdMax = 2;

  // Buffers for one batch size.
  struct Workspace {
    typename Mlp<S>::Workspace net;
    Matrix<S> eps, pre_tanh, action, std, log_prob, dy;
    Eigen::Array<bool, Eigen::Dynamic, Eigen::Dynamic> clamped;
  };

  TanhGaussianPolicy(int obs_dim, int action_dim, std::vector<int> hidden) : action_dim_(action_dim), net_(sizes(obs_dim, action_dim, hidden)) {}

  Mlp<S>& net() { return net_; }
  const Mlp<S>& net() const { return net_; }
  int action_dim() const { return action_dim_; }

  // Buffers for `batch` states and `repeats` samples of each (sample_repeated; 1 for the rest).
  Workspace workspace(int batch, int repeats = 1) const {
    Workspace ws{net_.workspace(batch), {}, {}, {}, {}, {}, {}, {}};
    const int samples = batch * repeats;
    for (Matrix<S>* m : {&ws.eps, &ws.pre_tanh, &ws.action, &ws.std}) m->resize(action_dim_, samples);
    ws.dy.resize(2 * action_dim_, samples);
    ws.log_prob.resize(1, samples);
    ws.clamped.resize(action_dim_, samples);
    return ws;
  }

  // Samples actions for the states `x` with the noise in ws.eps (filled by the caller);
  // leaves ws.action and ws.log_prob.
  void sample(const MatrixRef<S>& x, Workspace& ws) const { squash(net_.forward(x, ws.net), 1, ws); }

  // Samples `repeats` actions per state of `x` (B columns) with the network run once per
  // state, in a workspace(B, repeats): column n * B + b is sample n of state b, as sample()
  // on the states repeated would give. No backward follows it.
  void sample_repeated(const MatrixRef<S>& x, int repeats, Workspace& ws) const { squash(net_.forward(x, ws.net), repeats, ws); }

  // The deterministic action tanh(mean), into `action`.
  void mean_action(const MatrixRef<S>& x, typename Mlp<S>::Workspace& ws, Matrix<S>& action) const {
    action = net_.forward(x, ws).topRows(action_dim_).array().tanh();
  }

  // Backpropagates dL/d(action) and dL/d(log_prob) of the last sample() into the network's
  // parameter gradients (and into ws.net.input_grad when asked).
  void backward(const MatrixRef<S>& x, const MatrixRef<S>& d_action, const MatrixRef<S>& d_log_prob, Workspace& ws,
                bool input_grad = false) {
    for (Eigen::Index b = 0; b < x.cols(); ++b) {
      for (int i = 0; i < action_dim_; ++i) {
        const S a = ws.action(i, b);
        // u = mean + std eps; d log_prob / du = 2 tanh(u) (from the squashing term).
        const S du = d_action(i, b) * (S(1) - a * a) + d_log_prob(0, b) * S(2) * a;
        ws.dy(i, b) = du;
        const S d_log_std = du * ws.std(i, b) * ws.eps(i, b) - d_log_prob(0, b);
        ws.dy(action_dim_ + i, b) = ws.clamped(i, b) ? S(0) : d_log_std;
      }
    }
    net_.backward(x, ws.dy, ws.net, input_grad);
  }

  // tanh(mean) for a batch, into ws.action, with what mean_action_backward needs.
  void mean_action(const MatrixRef<S>& x, Workspace& ws) const { ws.action = net_.forward(x, ws.net).topRows(action_dim_).array().tanh(); }
  // Backpropagates dL/d(tanh(mean)) of the last mean_action(x, ws) into the parameter
  // gradients (deterministic behaviour cloning; the log-std head gets none).
  void mean_action_backward(const MatrixRef<S>& x, const MatrixRef<S>& d_action, Workspace& ws) {
    ws.dy.topRows(action_dim_) = d_action.array() * (S(1) - ws.action.array().square());
    ws.dy.bottomRows(action_dim_).setZero();
    net_.backward(x, ws.dy, ws.net);
  }

  // log pi(action | x) of given actions, for behaviour cloning, into ws.log_prob, with the
  // actions clipped to +-target_limit first: a data action at +-1 would ask atanh for
  // infinity (+-7.25 at 1 - 1e-6), outliers that drag the mean to saturation.
  // log_prob_backward then adds the gradients of sum_b d_log_prob_b * log_prob_b.
  void log_prob_of(const MatrixRef<S>& x, const MatrixRef<S>& action, Workspace& ws, S target_limit) const {
    const Matrix<S>& y = net_.forward(x, ws.net);
    const S half_log_two_pi = S(0.9189385332046727), limit = target_limit;
    for (Eigen::Index b = 0; b < x.cols(); ++b) {
      S lp = 0;
      for (int i = 0; i < action_dim_; ++i) {
        const S a = std::clamp(action(i, b), -limit, limit);
        const S raw = y(action_dim_ + i, b);
        ws.clamped(i, b) = raw < S(kLogStdMin) || raw > S(kLogStdMax);
        const S log_std = std::clamp(raw, S(kLogStdMin), S(kLogStdMax));
        ws.std(i, b) = std::exp(log_std);
        ws.pre_tanh(i, b) = std::atanh(a);
        ws.eps(i, b) = (ws.pre_tanh(i, b) - y(i, b)) / ws.std(i, b);
        ws.action(i, b) = a;
        lp += -S(0.5) * ws.eps(i, b) * ws.eps(i, b) - log_std - half_log_two_pi - std::log(S(1) - a * a);
      }
      ws.log_prob(0, b) = lp;
    }
  }
  void log_prob_backward(const MatrixRef<S>& x, const MatrixRef<S>& d_log_prob, Workspace& ws) {
    for (Eigen::Index b = 0; b < x.cols(); ++b) {
      for (int i = 0; i < action_dim_; ++i) {
        const S e = ws.eps(i, b);
        ws.dy(i, b) = d_log_prob(0, b) * e / ws.std(i, b);
        ws.dy(action_dim_ + i, b) = ws.clamped(i, b) ? S(0) : d_log_prob(0, b) * (e * e - S(1));
      }
    }
    net_.backward(x, ws.dy, ws.net);
  }
  // Weighted behaviour cloning of given actions (clipped as log_prob_of does): adds the
  // gradient of -mean_b weight_b log pi(action_b | x_b) to the network's and returns that
  // loss; d_log_prob is its scratch row.
  S cloning_backward(const MatrixRef<S>& x, const MatrixRef<S>& action, const MatrixRef<S>& weight, Workspace& ws,
                     Matrix<S>& d_log_prob, S target_limit) {
    log_prob_of(x, action, ws, target_limit);
    const S loss = weighted_log_likelihood_loss<S>(ws.log_prob, weight, d_log_prob);
    log_prob_backward(x, d_log_prob, ws);
    return loss;
  }

 private:
  // Actions, log-probabilities and what backward() needs from the network's output y (B
  // columns), each column used for `repeats` consecutive blocks of B samples.
  void squash(const Matrix<S>& y, int repeats, Workspace& ws) const {
    const Eigen::Index B = y.cols();
    const auto mean = y.topRows(action_dim_);
    const auto raw_log_std = y.bottomRows(action_dim_);
    for (int n = 0; n < repeats; ++n) {
      ws.clamped.middleCols(n * B, B) = (raw_log_std.array() < S(kLogStdMin)) || (raw_log_std.array() > S(kLogStdMax));
      ws.std.middleCols(n * B, B) = raw_log_std.cwiseMax(S(kLogStdMin)).cwiseMin(S(kLogStdMax)).array().exp();
      ws.pre_tanh.middleCols(n * B, B) = mean + ws.std.middleCols(n * B, B).cwiseProduct(ws.eps.middleCols(n * B, B));
    }
    ws.action = ws.pre_tanh.array().tanh();
    // log N(u; mean, std) - sum log(1 - tanh(u)^2), the latter as 2 (log 2 - u - softplus(-2u)).
    const S half_log_two_pi = S(0.9189385332046727);
    for (Eigen::Index b = 0; b < ws.action.cols(); ++b) {
      S lp = 0;
      for (int i = 0; i < action_dim_; ++i) {
        const S u = ws.pre_tanh(i, b), e = ws.eps(i, b);
        lp += -S(0.5) * e * e - std::log(ws.std(i, b)) - half_log_two_pi;
        lp -= S(2) * (S(0.6931471805599453) - u - softplus(S(-2) * u));
      }
      ws.log_prob(0, b) = lp;
    }
  }

  static std::vector<int> sizes(int obs_dim, int action_dim, std::vector<int> hidden) {
    hidden.insert(hidden.begin(), obs_dim);
    hidden.push_back(2 * action_dim);
    return hidden;
  }
  static S softplus(S x) { return x > S(20) ? x : std::log1p(std::exp(x)); }

  int action_dim_;
  Mlp<S> net_;
};

}  // namespace poce::nn

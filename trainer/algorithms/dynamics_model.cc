#include "trainer/algorithms/dynamics_model.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>

#include "shared/error.h"
#include "shared/max_cost.h"
#include "nn/losses.h"

namespace poce::trainer {

struct DynamicsModel::Member {
  nn::Mlp<float> net;
  nn::Adam<float> adam;
  Rng rng;
  nn::Mlp<float>::Workspace train_ws, eval_ws, step_ws, reader_ws;
  Matrix<float> reader_x;  // this member's next observations for the cost reader (its own: members may step side by side)
  Matrix<float> x, y, grad, log_var, dlog_var, grad_mean, grad_log_var;
  nn::Vector<float> best;  // the parameters of its best held-out epoch (its initial ones until then)
  double best_error = std::numeric_limits<double>::infinity();
  int stale = 0;
  std::vector<size_t> order;

  Member(std::vector<int> sizes, double lr, uint64_t seed) : net(std::move(sizes)), rng(seed) {
    net.init(rng);
    adam = nn::Adam<float>(lr, net.params().size());
    best = net.params();
  }
};

namespace {

constexpr float kGradClip = 10.0f;  // a rare jump (a goal respawning) must not throw a member off

// The rows of `data` as model targets (next_obs - obs; r; c), by column.
void model_targets(const TransitionArrays& d, Matrix<float>& y) {
  const size_t o = d.obs_dim, k = d.num_costs;
  y.resize(static_cast<Eigen::Index>(o + 1 + k), static_cast<Eigen::Index>(d.size));
  for (size_t i = 0; i < d.size; ++i) {
    float* yi = y.col(static_cast<Eigen::Index>(i)).data();
    for (size_t j = 0; j < o; ++j) yi[j] = d.next_obs[i * o + j] - d.obs[i * o + j];
    yi[o] = d.reward[i];
    std::copy_n(&d.cost[i * k], k, yi + o + 1);
  }
}

}  // namespace

void row_moments(const Matrix<float>& m, const std::vector<size_t>& cols, nn::Vector<float>& mean, nn::Vector<float>& std) {
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(m.rows()), sum_sq = Eigen::VectorXd::Zero(m.rows());
  for (size_t c : cols) {
    const Eigen::VectorXd v = m.col(static_cast<Eigen::Index>(c)).cast<double>();
    sum += v;
    sum_sq += v.cwiseProduct(v);
  }
  const double n = static_cast<double>(cols.size());
  const Eigen::VectorXd mu = sum / n, var = (sum_sq / n - mu.cwiseProduct(mu)).cwiseMax(0.0);
  mean = mu.cast<float>();
  std = var.cwiseSqrt().unaryExpr([](double s) { return s > 1e-3 ? s : 1.0; }).cast<float>();
}

std::vector<int> steps_left(const TransitionArrays& d) {
  std::vector<int> left(d.size, 1);
  for (size_t i = d.size; i-- > 0;)
    if (!(d.terminal[i] || d.timeout[i]) && i + 1 < d.size) left[i] = left[i + 1] + 1;
  return left;
}

void model_inputs(const TransitionArrays& d, Matrix<float>& x) {
  const size_t o = d.obs_dim, k = d.num_costs, a = d.action_dim;
  x.resize(static_cast<Eigen::Index>(o + k + a), static_cast<Eigen::Index>(d.size));
  for (size_t i = 0; i < d.size; ++i) {
    float* xi = x.col(static_cast<Eigen::Index>(i)).data();
    std::copy_n(&d.obs[i * o], o, xi);
    std::copy_n(&d.max_cost[i * k], k, xi + o);
    std::copy_n(&d.action[i * a], a, xi + o + k);
  }
}

void put_state(const TransitionArrays& d, size_t row, Eigen::Index column, Matrix<float>& state) {
  const Eigen::Index O = static_cast<Eigen::Index>(d.obs_dim), K = static_cast<Eigen::Index>(d.num_costs);
  state.col(column).head(O) = Eigen::Map<const Eigen::VectorXf>(&d.obs[row * d.obs_dim], O);
  state.col(column).tail(K) = Eigen::Map<const Eigen::VectorXf>(&d.max_cost[row * d.num_costs], K);
}

DynamicsModel::DynamicsModel(int obs_dim, int action_dim, int num_costs, DynamicsModelConfig config, uint64_t seed)
    : obs_dim_(obs_dim), action_dim_(action_dim), num_costs_(num_costs), targets_(obs_dim + 1 + num_costs), config_(std::move(config)),
      workers_(config_.threads) {
  if (config_.members < 1 || config_.batch < 1 || config_.max_epochs < 1 || config_.holdout_every < 2)
    throw Error("dynamics model: members, batch and epochs must be positive and holdout_every at least 2");
  for (int d : config_.masked_obs)
    if (d < 0 || d >= obs_dim) throw Error("dynamics model: masked observation dimension " + std::to_string(d) + " is out of range");
  auto sizes = [&](int inputs, int outputs) {
    std::vector<int> s{inputs};
    s.insert(s.end(), config_.hidden.begin(), config_.hidden.end());
    s.push_back(2 * outputs);  // means, then raw log-variances
    return s;
  };
  for (int m = 0; m < config_.members; ++m)
    members_.push_back(std::make_unique<Member>(sizes(obs_dim + num_costs + action_dim, targets_), config_.lr,
                                                derive_seed(seed, static_cast<uint64_t>(m), stream::kModelMember)));
  if (config_.cost_from_next_state)
    cost_reader_ = std::make_unique<Member>(sizes(obs_dim, num_costs), config_.lr,
                                            derive_seed(seed, static_cast<uint64_t>(config_.members), stream::kModelMember));
}

DynamicsModel::~DynamicsModel() = default;

namespace {

// Trains `m` on columns `train` of (x, y) until its error on columns `holdout` has not improved
// for `patience` epochs (or `max_epochs`), and keeps its best parameters; returns the epochs run.
int train_member(DynamicsModel::Member& m, const Matrix<float>& x, const Matrix<float>& y, const std::vector<size_t>& train,
                 const std::vector<size_t>& holdout, const DynamicsModelConfig& config, bool probabilistic) {
  const int B = config.batch;
  const Eigen::Index T = y.rows();
  const Eigen::Index chunk = std::min<Eigen::Index>(4096, static_cast<Eigen::Index>(holdout.size()));
  const float lo = static_cast<float>(config.min_log_var), hi = static_cast<float>(config.max_log_var);
  m.train_ws = m.net.workspace(B);
  m.eval_ws = m.net.workspace(static_cast<int>(chunk));
  auto holdout_error = [&] {
    double sum = 0;
    for (size_t start = 0; start < holdout.size(); start += static_cast<size_t>(chunk)) {
      const Eigen::Index n = std::min<Eigen::Index>(chunk, static_cast<Eigen::Index>(holdout.size() - start));
      m.x.resize(x.rows(), chunk);
      m.y.resize(T, chunk);
      for (Eigen::Index j = 0; j < chunk; ++j) {  // a short last chunk repeats its first column, not counted
        const size_t c = holdout[start + static_cast<size_t>(j < n ? j : 0)];
        m.x.col(j) = x.col(static_cast<Eigen::Index>(c));
        m.y.col(j) = y.col(static_cast<Eigen::Index>(c));
      }
      const Matrix<float>& out = m.net.forward(m.x, m.eval_ws);
      sum += (out.topRows(T).leftCols(n) - m.y.leftCols(n)).squaredNorm();
    }
    return sum / (static_cast<double>(holdout.size()) * static_cast<double>(T));
  };
  int epochs = 0;
  for (; epochs < config.max_epochs && m.stale < config.patience; ++epochs) {
    m.order = train;
    for (size_t i = m.order.size() - 1; i > 0; --i) std::swap(m.order[i], m.order[m.rng.below(i + 1)]);
    m.x.resize(x.rows(), B);
    m.y.resize(T, B);
    for (size_t start = 0; start + static_cast<size_t>(B) <= m.order.size(); start += static_cast<size_t>(B)) {
      for (int j = 0; j < B; ++j) {
        m.x.col(j) = x.col(static_cast<Eigen::Index>(m.order[start + static_cast<size_t>(j)]));
        m.y.col(j) = y.col(static_cast<Eigen::Index>(m.order[start + static_cast<size_t>(j)]));
      }
      m.net.zero_grad();
      const Matrix<float>& out = m.net.forward(m.x, m.train_ws);
      m.grad.resize(2 * T, B);
      if (probabilistic) {
        nn::bound_log_variance<float>(out.bottomRows(T), lo, hi, m.log_var, m.dlog_var);
        nn::gaussian_nll_loss<float>(out.topRows(T), m.log_var, m.y, m.grad_mean, m.grad_log_var);
        m.grad.topRows(T) = m.grad_mean;
        m.grad.bottomRows(T) = m.grad_log_var.cwiseProduct(m.dlog_var);
      } else {
        nn::mse_loss<float>(out.topRows(T), m.y, m.grad_mean);
        m.grad.topRows(T) = m.grad_mean;
        m.grad.bottomRows(T).setZero();
      }
      m.net.backward(m.x, m.grad, m.train_ws);
      nn::clip_grad_norm(m.net.grads(), kGradClip);
      m.adam.update(m.net.params(), m.net.grads());
    }
    const double error = holdout_error();
    if (error < m.best_error) m.best_error = error, m.best = m.net.params(), m.stale = 0;
    else ++m.stale;
  }
  m.net.params() = m.best;
  return epochs;
}

}  // namespace

ModelFit DynamicsModel::fit(const TransitionArrays& data) {
  if (static_cast<int>(data.obs_dim) != obs_dim_ || static_cast<int>(data.action_dim) != action_dim_ ||
      static_cast<int>(data.num_costs) != num_costs_)
    throw Error("dynamics model: the data's dimensions differ from the model's");
  const auto started = std::chrono::steady_clock::now();
  Matrix<float> x, y;
  model_inputs(data, x);
  model_targets(data, y);
  std::vector<size_t> train, holdout;
  for (size_t i = 0; i < data.size; ++i) (data.episode_id[i] % config_.holdout_every ? train : holdout).push_back(i);
  if (train.size() < static_cast<size_t>(config_.batch)) throw Error("dynamics model: fewer training transitions than one batch");
  if (holdout.empty()) holdout = train;  // too few episodes to hold one out: stop on the training error
  row_moments(x, train, input_mean_, input_std_);
  row_moments(y, train, target_mean_, target_std_);
  x = ((x.colwise() - input_mean_).array().colwise() / input_std_.array()).matrix();
  y = ((y.colwise() - target_mean_).array().colwise() / target_std_.array()).matrix();
  for (int d : config_.masked_obs) x.row(d).setZero(), y.row(d).setZero();  // no input, and frozen in rollouts: nothing to learn
  Matrix<float> reader_x, reader_y;  // standardised next obs (masked rows 0) -> standardised costs
  if (cost_reader_) {
    standardise_obs(Eigen::Map<const Matrix<float>>(data.next_obs.data(), obs_dim_, x.cols()), reader_x);
    reader_y = y.bottomRows(num_costs_);
  }
  ModelFit fit;
  std::vector<int> epochs(members_.size() + 1, 0);
  auto share = [&](int thread) {  // member m, then the cost reader as one more task
    for (int m = thread; m <= config_.members; m += workers_.threads()) {
      if (m < config_.members) epochs[static_cast<size_t>(m)] = train_member(*members_[static_cast<size_t>(m)], x, y, train, holdout, config_, config_.probabilistic);
      else if (cost_reader_) epochs[static_cast<size_t>(m)] = train_member(*cost_reader_, reader_x, reader_y, train, holdout, config_, false);
    }
  };
  workers_.run_each(share);
  fit.epochs = *std::max_element(epochs.begin(), epochs.end());
  for (auto& m : members_) fit.holdout_mse.push_back(m->best_error);
  if (cost_reader_) fit.cost_reader_mse = cost_reader_->best_error;
  fit.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return fit;
}

void DynamicsModel::save(nn::Checkpoint& checkpoint) const {
  for (size_t m = 0; m < members_.size(); ++m) nn::put_tensor(checkpoint, "member_" + std::to_string(m), members_[m]->net.params());
  if (cost_reader_) nn::put_tensor(checkpoint, "cost_reader", cost_reader_->net.params());
  nn::put_tensor(checkpoint, "input_mean", input_mean_);
  nn::put_tensor(checkpoint, "input_std", input_std_);
  nn::put_tensor(checkpoint, "target_mean", target_mean_);
  nn::put_tensor(checkpoint, "target_std", target_std_);
}

void DynamicsModel::load(const nn::Checkpoint& checkpoint) {
  for (size_t m = 0; m < members_.size(); ++m) nn::get_tensor(checkpoint, "member_" + std::to_string(m), members_[m]->net.params());
  if (cost_reader_) nn::get_tensor(checkpoint, "cost_reader", cost_reader_->net.params());
  input_mean_.resize(obs_dim_ + num_costs_ + action_dim_);
  input_std_.resize(input_mean_.size());
  target_mean_.resize(targets_);
  target_std_.resize(targets_);
  nn::get_tensor(checkpoint, "input_mean", input_mean_);
  nn::get_tensor(checkpoint, "input_std", input_std_);
  nn::get_tensor(checkpoint, "target_mean", target_mean_);
  nn::get_tensor(checkpoint, "target_std", target_std_);
}

void DynamicsModel::standardise_inputs(const Matrix<float>& state, const Matrix<float>& action, Matrix<float>& x) const {
  x.resize(state.rows() + action.rows(), state.cols());
  x.topRows(state.rows()) = state;
  x.bottomRows(action.rows()) = action;
  x = ((x.colwise() - input_mean_).array().colwise() / input_std_.array()).matrix();
  for (int d : config_.masked_obs) x.row(d).setZero();
}

void DynamicsModel::standardise_obs(const Eigen::Ref<const Matrix<float>>& obs, Matrix<float>& x) const {
  x = ((obs.colwise() - input_mean_.head(obs_dim_)).array().colwise() / input_std_.head(obs_dim_).array()).matrix();
  for (int d : config_.masked_obs) x.row(d).setZero();
}

void DynamicsModel::step(int member, const Matrix<float>& state, const Matrix<float>& action, Matrix<float>& next, Matrix<float>& reward,
                         Matrix<float>& cost, Matrix<float>& increment, Rng* noise) {
  if (input_mean_.size() == 0) throw Error("dynamics model: step before fit");
  Member& m = *members_.at(static_cast<size_t>(member));
  standardise_inputs(state, action, m.x);
  if (m.step_ws.batch != state.cols()) m.step_ws = m.net.workspace(static_cast<int>(state.cols()));
  const Matrix<float>& out = m.net.forward(m.x, m.step_ws);
  m.y = out.topRows(targets_);
  if (noise) {
    if (!config_.probabilistic) throw Error("dynamics model: sampled steps need Gaussian heads");
    nn::bound_log_variance<float>(out.bottomRows(targets_), static_cast<float>(config_.min_log_var), static_cast<float>(config_.max_log_var),
                                  m.log_var, m.dlog_var);
    for (Eigen::Index i = 0; i < m.y.size(); ++i) m.y.data()[i] += std::exp(0.5f * m.log_var.data()[i]) * static_cast<float>(noise->normal());
  }
  m.y = ((m.y.array().colwise() * target_std_.array()).colwise() + target_mean_.array()).matrix();  // in place: no allocation per step
  const Matrix<float>& predicted = m.y;
  const Eigen::Index B = state.cols(), O = obs_dim_, K = num_costs_;
  next.resize(state.rows(), B);
  next.topRows(O) = state.topRows(O) + predicted.topRows(O);
  for (int d : config_.masked_obs) next.row(d) = state.row(d);
  reward = predicted.row(O);
  if (cost_reader_) {  // the costs of where the step lands, in the targets' standardised units
    standardise_obs(next.topRows(O), m.reader_x);
    if (m.reader_ws.batch != B) m.reader_ws = cost_reader_->net.workspace(static_cast<int>(B));
    const Matrix<float>& c = cost_reader_->net.forward(m.reader_x, m.reader_ws);
    cost = ((c.topRows(K).array().colwise() * target_std_.tail(K).array()).colwise() + target_mean_.tail(K).array()).matrix();
  } else {
    cost = predicted.bottomRows(K);
  }
  cost = cost.cwiseMax(0.0f).cwiseMin(1.0f);
  increment.resize(K, B);
  for (Eigen::Index j = 0; j < B; ++j)
    for (Eigen::Index k = 0; k < K; ++k) {
      float max_cost = state(O + k, j);
      increment(k, j) = advance_max_cost(cost(k, j), max_cost);
      next(O + k, j) = max_cost;
    }
}

}  // namespace poce::trainer

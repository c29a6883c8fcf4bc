#include "trainer/algorithms/latent_model.h"

#include <chrono>
#include <limits>

#include "shared/error.h"
#include "trainer/algorithms/dynamics_model.h"

namespace poce::trainer {

namespace {

constexpr float kGradClip = 10.0f;  // per network, as the dynamics model's members
constexpr int kHoldoutBatches = 8;  // held-out sequences: this many batches, drawn once

}  // namespace

LatentModel::LatentModel(int obs_dim, int action_dim, int num_costs, LatentModelConfig config, uint64_t seed)
    : obs_dim_(obs_dim), action_dim_(action_dim), num_costs_(num_costs), config_(std::move(config)), seed_(seed),
      net_(obs_dim + num_costs, action_dim, 1 + num_costs, config_.latent, config_.hidden) {
  if (config_.latent < 1 || config_.horizon < 1 || config_.batch < 1 || config_.updates < 1 || config_.eval_every < 1 || config_.holdout_every < 2)
    throw Error("latent model: latent size, horizon, batch, updates and eval_every must be positive and holdout_every at least 2");
  Rng init(derive_seed(seed, 0, stream::kLatentModel));
  net_.init(init);
  weight_.resize(1 + num_costs);
  weight_[0] = static_cast<float>(config_.reward_weight);
  weight_.tail(num_costs).setConstant(static_cast<float>(config_.cost_weight));
  const int K = config_.horizon, B = config_.batch;
  states_.assign(static_cast<size_t>(K + 1), Matrix<float>(obs_dim + num_costs, B));
  actions_.assign(static_cast<size_t>(K), Matrix<float>(action_dim, B));
  targets_.assign(static_cast<size_t>(K), Matrix<float>(1 + num_costs, B));
  train_ws_ = net_.workspace(K, B);
}

void LatentModel::gather(const TransitionArrays& d, const std::vector<size_t>& rows, size_t first) {
  const Eigen::Index C = num_costs_, A = action_dim_;
  for (int j = 0; j < config_.batch; ++j) {
    const size_t start = rows[first + static_cast<size_t>(j)];
    for (int t = 0; t <= config_.horizon; ++t) {
      const size_t r = start + static_cast<size_t>(t);
      put_state(d, r, j, states_[static_cast<size_t>(t)]);
      auto s = states_[static_cast<size_t>(t)].col(j);
      s = (s - state_mean_).cwiseQuotient(state_std_);
      if (t == config_.horizon) break;
      actions_[static_cast<size_t>(t)].col(j) = Eigen::Map<const Eigen::VectorXf>(&d.action[r * d.action_dim], A);
      auto y = targets_[static_cast<size_t>(t)].col(j);
      y[0] = d.reward[r];
      y.tail(C) = Eigen::Map<const Eigen::VectorXf>(&d.cost[r * d.num_costs], C);
      y = (y - target_mean_).cwiseQuotient(target_std_);
    }
  }
}

LatentFit LatentModel::fit(const TransitionArrays& d) {
  if (static_cast<int>(d.obs_dim) != obs_dim_ || static_cast<int>(d.action_dim) != action_dim_ || static_cast<int>(d.num_costs) != num_costs_)
    throw Error("latent model: the data's dimensions differ from the model's");
  const auto started = std::chrono::steady_clock::now();
  const int K = config_.horizon, B = config_.batch;
  const std::vector<int> left = steps_left(d);
  std::vector<size_t> train_rows, train_starts, held_starts;  // starts: rows with K more states in their episode
  for (size_t i = 0; i < d.size; ++i) {
    const bool held = d.episode_id[i] % static_cast<uint64_t>(config_.holdout_every) == 0;
    if (!held) train_rows.push_back(i);
    if (left[i] > K) (held ? held_starts : train_starts).push_back(i);
  }
  if (train_starts.empty()) throw Error("latent model: no training episode is longer than the horizon " + std::to_string(K));
  if (held_starts.empty()) held_starts = train_starts;  // too few episodes to hold one out: stop on the training loss
  Matrix<float> x, y(1 + num_costs_, static_cast<Eigen::Index>(d.size));
  model_inputs(d, x);
  for (size_t i = 0; i < d.size; ++i) {
    y(0, static_cast<Eigen::Index>(i)) = d.reward[i];
    for (int k = 0; k < num_costs_; ++k) y(1 + k, static_cast<Eigen::Index>(i)) = d.cost[i * d.num_costs + static_cast<size_t>(k)];
  }
  row_moments(x.topRows(obs_dim_ + num_costs_), train_rows, state_mean_, state_std_);
  row_moments(y, train_rows, target_mean_, target_std_);

  Rng batches(derive_seed(seed_, 1, stream::kLatentModel)), draw_held(derive_seed(seed_, 2, stream::kLatentModel));
  std::vector<size_t> held(static_cast<size_t>(kHoldoutBatches * B)), rows(static_cast<size_t>(B));
  for (size_t& r : held) r = held_starts[draw_held.below(held_starts.size())];
  const float consistency = static_cast<float>(config_.consistency_weight), rho = static_cast<float>(config_.rho);
  auto holdout_loss = [&] {
    double sum = 0;
    for (int b = 0; b < kHoldoutBatches; ++b) {
      gather(d, held, static_cast<size_t>(b * B));
      net_.consistency_targets(states_, train_ws_);
      sum += net_.loss(states_, actions_, targets_, weight_, consistency, rho, train_ws_, false);
    }
    return sum / kHoldoutBatches;
  };
  nn::Mlp<float>* nets[] = {&net_.encoder(), &net_.step(), &net_.head()};
  std::vector<nn::Adam<float>> adam;
  std::vector<nn::Vector<float>> best;
  for (nn::Mlp<float>* n : nets) adam.emplace_back(config_.lr, n->params().size()), best.push_back(n->params());
  LatentFit fit;
  fit.holdout_loss = std::numeric_limits<double>::infinity();
  for (int u = 1; u <= config_.updates; ++u) {
    for (size_t& r : rows) r = train_starts[batches.below(train_starts.size())];
    gather(d, rows, 0);
    net_.zero_grad();
    net_.consistency_targets(states_, train_ws_);
    net_.loss(states_, actions_, targets_, weight_, consistency, rho, train_ws_, true);
    for (size_t n = 0; n < 3; ++n) {
      nn::clip_grad_norm(nets[n]->grads(), kGradClip);
      adam[n].update(nets[n]->params(), nets[n]->grads());
    }
    if (u % config_.eval_every == 0 || u == config_.updates)
      if (const double loss = holdout_loss(); loss < fit.holdout_loss) {
        fit.holdout_loss = loss, fit.best_update = u;
        for (size_t n = 0; n < 3; ++n) best[n] = nets[n]->params();
      }
  }
  for (size_t n = 0; n < 3; ++n) nets[n]->params() = best[n];
  fit.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return fit;
}

void LatentModel::encode(const Matrix<float>& state, Matrix<float>& z) {
  if (state_mean_.size() == 0) throw Error("latent model: encode before fit");
  state_x_ = (state.colwise() - state_mean_).array().colwise() / state_std_.array();
  if (encode_ws_.batch != state.cols()) encode_ws_ = net_.encoder().workspace(static_cast<int>(state.cols()));
  z = net_.encoder().forward(state_x_, encode_ws_);
}

void LatentModel::step(const Matrix<float>& z, const Matrix<float>& action, Matrix<float>& next, Matrix<float>& reward, Matrix<float>& cost) {
  const Eigen::Index B = z.cols(), D = net_.latent();
  input_.resize(D + action_dim_, B);
  input_.topRows(D) = z;
  input_.bottomRows(action_dim_) = action;
  if (step_ws_.batch != B) step_ws_ = net_.step().workspace(static_cast<int>(B)), head_ws_ = net_.head().workspace(static_cast<int>(B));
  next = net_.step().forward(input_, step_ws_);
  const Matrix<float>& y = net_.head().forward(input_, head_ws_);
  reward = y.row(0).array() * target_std_[0] + target_mean_[0];
  cost = ((y.bottomRows(num_costs_).array().colwise() * target_std_.tail(num_costs_).array()).colwise() + target_mean_.tail(num_costs_).array())
             .matrix()
             .cwiseMax(0.0f)
             .cwiseMin(1.0f);
}

}  // namespace poce::trainer

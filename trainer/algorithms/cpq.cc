#include "trainer/algorithms/cpq.h"

#include <algorithm>
#include <cmath>

#include "shared/error.h"
#include "trainer/algorithms/settings_flags.h"
#include "nn/losses.h"
#include "nn/noise.h"

namespace poce::trainer {

using nn::Adam;
using nn::TwinCritic;

struct CpqLag::Scratch {
  nn::TanhGaussianPolicy<float>::Workspace pi_next, pi_state;
  std::vector<TwinCritic<float>::Workspace> data, next, pi;
  Matrix<float> target, grad0, grad1, safe_next, kl, ood_mask, ood_grad, safe_pi, action_grad, zero_log_prob, dq;
};

void add_cpq_flags(CLI::App& app, CpqConfig& c) {
  const std::string group = "CPQ-Lag";
  add_setting(app, "--cpq-alpha-lr", c.alpha_lr, "Learning rate of log alpha, the out-of-distribution cost weight")->check(CLI::PositiveNumber)->group(group);
  add_setting(app, "--cpq-log-alpha-init", c.log_alpha_init, "Initial log alpha")->group(group);
  add_setting(app, "--cpq-log-alpha-min", c.log_alpha_min, "Lower clip of log alpha")->group(group);
  add_setting(app, "--cpq-log-alpha-max", c.log_alpha_max, "Upper clip of log alpha")->group(group);
  add_setting(app, "--cpq-ood-quantile", c.ood_quantile, "Policy actions above this quantile of the CVAE's KL count as out of distribution")
      ->check(CLI::Range(0.0, 1.0))->group(group);
  add_setting(app, "--cpq-lambda-lr", c.lambda_lr, "Learning rate of the increments' multipliers")->check(CLI::PositiveNumber)->group(group);
  add_setting(app, "--cpq-lambda-init", c.lambda_init, "Initial increments' multipliers")->check(CLI::NonNegativeNumber)->group(group);
}

CpqLag::CpqLag(const TrainingConfig& shared, const CpqConfig& config, int obs_dim, int action_dim, int num_costs, uint64_t seed)
    : shared_(shared), config_(config), state_dim_(obs_dim + num_costs), action_dim_(action_dim), num_costs_(num_costs), rng_(seed),
      actor_(state_dim_, action_dim, shared.hidden), behaviour_(state_dim_, action_dim, shared.cvae_hidden, shared.cvae_lr, shared.batch),
      scratch_(std::make_unique<Scratch>()) {
  actor_.net().init(rng_);
  behaviour_.init(rng_);
  actor_adam_ = Adam<float>(shared.actor_lr, actor_.net().params().size());
  const int B = shared.batch;
  Scratch& s = *scratch_;
  for (int c = 0; c < 1 + 2 * num_costs; ++c) {
    critics_.add(state_dim_, action_dim, shared.hidden, shared.critic_lr, rng_);
    s.data.push_back(critics_[c].workspace(B));
    s.next.push_back(critics_[c].workspace(B));
    s.pi.push_back(critics_[c].workspace(B));
  }
  for (int k = 0; k < num_costs; ++k) {
    log_alpha_.push_back(nn::Vector<float>::Constant(1, static_cast<float>(config.log_alpha_init)));
    alpha_adams_.emplace_back(config.alpha_lr, 1);
    lambda_.emplace_back(config.lambda_init, config.lambda_lr);
  }
  s.pi_next = actor_.workspace(B);
  s.pi_state = actor_.workspace(B);
  s.zero_log_prob = Matrix<float>::Zero(1, B);
}

CpqLag::~CpqLag() = default;

void CpqLag::quantile_mask(const Matrix<float>& values, double q, Matrix<float>& mask) {
  std::vector<float> sorted(values.data(), values.data() + values.size());
  const size_t i = std::min(sorted.size() - 1, static_cast<size_t>(q * (sorted.size() - 1) + 0.5));
  std::nth_element(sorted.begin(), sorted.begin() + i, sorted.end());
  mask = (values.array() > sorted[i]).cast<float>();
}

StepStats CpqLag::update(const Batch& b) {
  Scratch& s = *scratch_;
  const int B = shared_.batch, critics = 1 + 2 * num_costs_;
  const float threshold = static_cast<float>(shared_.limits().critic_cost_limit()), gamma = static_cast<float>(shared_.gamma);
  StepStats stats;
  // The behaviour model, for the out-of-distribution test.
  stats["cvae_loss"] = behaviour_.update(b, static_cast<float>(shared_.kl_weight), rng_).total;

  nn::fill_normal(rng_, s.pi_next.eps);
  actor_.sample(b.next_state, s.pi_next);
  nn::fill_normal(rng_, s.pi_state.eps);
  actor_.sample(b.state, s.pi_state);
  for (int c = 0; c < critics; ++c) critics_.target(c).forward(b.next_state, s.pi_next.action, s.next[c]);
  // Next states whose cost value is within the threshold for every cost keep their reward backup.
  s.safe_next = Matrix<float>::Ones(1, B);
  for (int k = 0; k < num_costs_; ++k) s.safe_next.array() *= (s.next[CriticSet::cumulative_index(k)].min_q.array() <= threshold).cast<float>();
  behaviour_.cvae.kl_per_sample(b.state, s.pi_state.action, behaviour_.ws, s.kl);
  quantile_mask(s.kl, config_.ood_quantile, s.ood_mask);
  const float ood_count = std::max(1.0f, s.ood_mask.sum());

  for (int c = 0; c < critics; ++c) {
    const bool increment = CriticSet::is_increment(c), cumulative = c > 0 && !increment;
    const int k = CriticSet::cost_of(c);
    auto& critic = critics_[c];
    if (c == 0) s.target = b.reward.array() + gamma * b.not_terminal.array() * s.safe_next.array() * s.next[0].min_q.array();
    else if (increment) s.target = b.increment.row(k).array() + b.not_terminal.array() * s.next[c].min_q.array();
    else s.target = b.cost.row(k).array() + gamma * b.not_terminal.array() * s.next[c].min_q.array();
    auto ood_penalty = [&] {
      if (!cumulative) return;
      // Push the cost value up on out-of-distribution policy actions: loss -= alpha * mean_ood Q^c.
      const float alpha = std::exp(log_alpha_[k][0]);
      critic.forward(b.state, s.pi_state.action, s.pi[c]);
      s.ood_grad = s.ood_mask * (-alpha / ood_count);
      critic.backward(s.ood_grad, s.ood_grad, s.pi[c]);
      const float penalty = (s.pi[c].min_q.array() * s.ood_mask.array()).sum() / ood_count;
      // alpha grows while the penalised values sit below the threshold.
      nn::Vector<float> grad = nn::Vector<float>::Constant(1, alpha * (penalty - threshold));
      alpha_adams_[k].update(log_alpha_[k], grad);
      log_alpha_[k][0] = std::clamp(log_alpha_[k][0], static_cast<float>(config_.log_alpha_min), static_cast<float>(config_.log_alpha_max));
      stats["ood_cost_value_" + std::to_string(k)] = penalty;
      stats["log_alpha_" + std::to_string(k)] = log_alpha_[k][0];
    };
    stats[CriticSet::loss_name(c)] = critics_.fit(c, b, s.target, s.data[c], s.grad0, s.grad1, static_cast<float>(shared_.grad_clip), ood_penalty);
  }

  // Actor: -mean(1[Q^c <= threshold] Q^r) + sum_k lambda_D,k mean(Q^D_k), at a ~ pi(s).
  s.safe_pi = Matrix<float>::Ones(1, B);
  for (int k = 0; k < num_costs_; ++k) {
    critics_[CriticSet::cumulative_index(k)].forward(b.state, s.pi_state.action, s.pi[CriticSet::cumulative_index(k)]);
    s.safe_pi.array() *= (s.pi[CriticSet::cumulative_index(k)].min_q.array() <= threshold).cast<float>();
  }
  s.action_grad = Matrix<float>::Zero(action_dim_, B);
  double actor_loss = 0;
  for (int c = 0; c < critics; ++c) {
    if (c > 0 && (c - 1) % 2 == 0) continue;  // the cumulative critics act through the mask
    const int k = CriticSet::cost_of(c);
    const float lambda = c == 0 ? 0.0f : static_cast<float>(lambda_[k].value());
    auto& critic = critics_[c];
    critic.forward(b.state, s.pi_state.action, s.pi[c]);
    s.dq = c == 0 ? Matrix<float>(-s.safe_pi / B) : Matrix<float>::Constant(1, B, lambda / B);
    s.action_grad += critic.action_gradient(0, s.dq, s.pi[c]);
    actor_loss += c == 0 ? -(s.safe_pi.array() * critic.q(0, s.pi[c]).array()).mean() : lambda * critic.q(0, s.pi[c]).mean();
    if (c > 0) {  // lambda_D rises while the increment value at the policy's actions is above D_bar
      const double value = s.pi[c].min_q.mean();
      lambda_[k].update(value, shared_.limits().statewise_limit);
      stats["lambda_increment_" + std::to_string(k)] = lambda_[k].value();
    }
  }
  actor_.net().zero_grad();
  actor_.backward(b.state, s.action_grad, s.zero_log_prob, s.pi_state);
  nn::clip_grad_norm(actor_.net().grads(), static_cast<float>(shared_.grad_clip));
  actor_adam_.update(actor_.net().params(), actor_.net().grads());
  stats["actor_loss"] = actor_loss;
  stats["safe_fraction"] = s.safe_pi.mean();
  critics_.polyak(static_cast<float>(shared_.tau));
  return stats;
}

void CpqLag::visit_state(const StateVisitor& f) {
  f("actor", actor_.net().params(), &actor_adam_);
  BehaviourModel::visit(behaviour_, f);
  CriticSet::visit(critics_, f);
  for (size_t k = 0; k < log_alpha_.size(); ++k) {
    f("log_alpha" + std::to_string(k), log_alpha_[k], &alpha_adams_[k]);
    LearntMultiplier::visit(lambda_[k], "lambda" + std::to_string(k), f);
  }
}

CriticRows CpqLag::critic_rows(const Batch& b) { return critics_.rows_on_data(b, scratch_->data); }

AlgorithmEntry cpq_lag_algorithm() { return algorithm_entry<CpqLag, CpqConfig>("cpq-lag", "constraints penalised Q-learning", add_cpq_flags); }

}  // namespace poce::trainer

#include "trainer/algorithms/ccrr.h"

#include <algorithm>
#include <cmath>

#include "shared/error.h"
#include "trainer/algorithms/settings_flags.h"
#include "nn/losses.h"
#include "nn/noise.h"

namespace poce::trainer {

using nn::Adam;
using nn::TwinCritic;

struct Ccrr::Scratch {
  nn::TanhGaussianPolicy<float>::Workspace pi_next, pi_rep, pi_state, bc;
  std::vector<TwinCritic<float>::Workspace> data, next, rep, pi;
  Matrix<float> s_rep, target, grad0, grad1, advantage, weight, bc_grad, value;
};

void add_ccrr_flags(CLI::App& app, CcrrConfig& c) {
  add_setting(app, "--ccrr-beta", c.beta, "C-CRR advantage temperature")->check(CLI::PositiveNumber)->group("C-CRR");
  add_setting(app, "--lambda-lr", c.lambda_lr, "Learning rate of the Lagrange multipliers (ccrr)")->check(CLI::PositiveNumber)->group("C-CRR");
  add_setting(app, "--lambda-init", c.lambda_init, "Initial Lagrange multipliers (ccrr)")->check(CLI::NonNegativeNumber)->group("C-CRR");
}

Ccrr::Ccrr(const TrainingConfig& shared, const CcrrConfig& config, int obs_dim, int action_dim, int num_costs, uint64_t seed)
    : shared_(shared), config_(config), state_dim_(obs_dim + num_costs), action_dim_(action_dim), num_costs_(num_costs), rng_(seed),
      actor_(state_dim_, action_dim, shared.hidden), scratch_(std::make_unique<Scratch>()) {
  if (!(config.beta > 0)) throw Error("--ccrr-beta must be positive");
  actor_.net().init(rng_);
  actor_adam_ = Adam<float>(shared.actor_lr, actor_.net().params().size());
  const int B = shared.batch, N = shared.samples;
  Scratch& s = *scratch_;
  for (int c = 0; c < 1 + 2 * num_costs; ++c) {
    critics_.add(state_dim_, action_dim, shared.hidden, shared.critic_lr, rng_);
    s.data.push_back(critics_[c].workspace(B));
    s.next.push_back(critics_[c].workspace(B));
    s.rep.push_back(critics_[c].workspace(N * B));
    s.pi.push_back(critics_[c].workspace(B));
  }
  for (int i = 0; i < 2 * num_costs; ++i) multipliers_.emplace_back(config.lambda_init, config.lambda_lr);
  s.pi_next = actor_.workspace(B);
  s.pi_state = actor_.workspace(B);
  s.pi_rep = actor_.workspace(B, N);
  s.bc = actor_.workspace(B);
  s.s_rep.resize(state_dim_, N * B);
  s.weight.resize(1, B);
}

Ccrr::~Ccrr() = default;

void Ccrr::update_multiplier(int i, double value, double limit) { multipliers_[i].update(value, limit); }

StepStats Ccrr::update(const Batch& b) {
  Scratch& s = *scratch_;
  const int B = shared_.batch, N = shared_.samples, critics = 1 + 2 * num_costs_;
  StepStats stats;
  // Critics: TD targets at a' ~ pi(s'); rewards and costs discounted, increments not.
  nn::fill_normal(rng_, s.pi_next.eps);
  actor_.sample(b.next_state, s.pi_next);
  for (int c = 0; c < critics; ++c) {
    critics_.target(c).forward(b.next_state, s.pi_next.action, s.next[c]);
    const bool increment = CriticSet::is_increment(c);
    const auto signal = c == 0 ? b.reward.row(0) : increment ? b.increment.row(CriticSet::cost_of(c)) : b.cost.row(CriticSet::cost_of(c));
    const float discount = increment ? 1.0f : static_cast<float>(shared_.gamma);
    s.target = signal.array() + discount * b.not_terminal.array() * s.next[c].min_q.array();
    stats[CriticSet::loss_name(c)] = critics_.fit(c, b, s.target, s.data[c], s.grad0, s.grad1, static_cast<float>(shared_.grad_clip));
  }
  // Advantages against V(s) = mean over N policy actions, with the updated critics.
  for (int n = 0; n < N; ++n) s.s_rep.middleCols(n * B, B) = b.state;
  nn::fill_normal(rng_, s.pi_rep.eps);
  actor_.sample_repeated(b.state, N, s.pi_rep);
  nn::fill_normal(rng_, s.pi_state.eps);
  actor_.sample(b.state, s.pi_state);
  s.weight.setZero();
  for (int c = 0; c < critics; ++c) {
    critics_[c].forward(b.state, b.action, s.data[c]);
    critics_[c].forward(s.s_rep, s.pi_rep.action, s.rep[c]);
    s.value = Eigen::Map<const Matrix<float>>(s.rep[c].min_q.data(), B, N).rowwise().mean().transpose();
    s.advantage = s.data[c].min_q - s.value;
    const float coefficient = c == 0 ? 1.0f : -static_cast<float>(multiplier(c - 1));
    s.weight += coefficient * s.advantage;
    if (c > 0) {  // the constraint value at the policy's actions drives the multiplier
      critics_[c].forward(b.state, s.pi_state.action, s.pi[c]);
      const bool increment = CriticSet::is_increment(c);
      const double limit = increment ? shared_.limits().statewise_limit : shared_.limits().critic_cost_limit();
      const double value = s.pi[c].min_q.mean();
      update_multiplier(c - 1, value, limit);
      stats[std::string(increment ? "lambda_increment_" : "lambda_cumulative_") + std::to_string(CriticSet::cost_of(c))] = multiplier(c - 1);
      stats[std::string(increment ? "j_increment_" : "j_cumulative_") + std::to_string(CriticSet::cost_of(c))] = value;
    }
  }
  s.weight = (s.weight.array() / static_cast<float>(config_.beta)).exp().min(1e10f);
  // Advantage-weighted behaviour cloning.
  actor_.net().zero_grad();
  const float loss = actor_.cloning_backward(b.state, b.action, s.weight, s.bc, s.bc_grad, static_cast<float>(shared_.action_target_limit));
  nn::clip_grad_norm(actor_.net().grads(), static_cast<float>(shared_.grad_clip));
  actor_adam_.update(actor_.net().params(), actor_.net().grads());
  stats["actor_loss"] = loss;
  stats["mean_weight"] = s.weight.mean();
  critics_.polyak(static_cast<float>(shared_.tau));
  return stats;
}

void Ccrr::visit_state(const StateVisitor& visit) {
  visit("actor", actor_.net().params(), &actor_adam_);
  CriticSet::visit(critics_, visit);
  for (size_t i = 0; i < multipliers_.size(); ++i) LearntMultiplier::visit(multipliers_[i], "multiplier" + std::to_string(i), visit);
}

CriticRows Ccrr::critic_rows(const Batch& b) { return critics_.rows_on_data(b, scratch_->data); }

AlgorithmEntry ccrr_algorithm() { return algorithm_entry<Ccrr, CcrrConfig>("ccrr", "constrained CRR", add_ccrr_flags); }

}  // namespace poce::trainer

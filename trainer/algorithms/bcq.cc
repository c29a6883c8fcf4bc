#include "trainer/algorithms/bcq.h"

#include <algorithm>
#include <cmath>

#include "trainer/algorithms/settings_flags.h"
#include "nn/losses.h"
#include "nn/noise.h"

namespace poce::trainer {

using nn::Adam;
using nn::TwinCritic;

double PidLagrangian::update(double error) {
  const double derivative = std::max(0.0, error - state[1]);
  state[0] = static_cast<float>(std::max(0.0, state[0] + error));
  state[1] = static_cast<float>(error);
  return std::max(0.0, kp * std::max(0.0, error) + ki * state[0] + kd * derivative);
}

struct BcqLag::Scratch {
  // Batch x samples columns for the targets; batch columns for the losses and the actor.
  Matrix<float> next_rep, z_next, decoder_input_next, z, decoder_input, target, mixed, best, grad0, grad1, action_grad, dq0, dq1;
  nn::Mlp<float>::Workspace decoder_next, decoder;
  nn::PerturbationActor<float>::Workspace perturb_next, perturb;
  std::vector<TwinCritic<float>::Workspace> next, data, pi;
};

// Evaluation's actor; its buffers follow the number of states it is given.
class BcqLag::ModeActor final : public Actor {
 public:
  explicit ModeActor(BcqLag& bcq) : bcq_(bcq) {}
  int state_dim() const override { return bcq_.state_dim_; }
  int action_dim() const override { return bcq_.action_dim_; }
  void act(const nn::MatrixRef<float>& state, Matrix<float>& action) override {
    const int n = static_cast<int>(state.cols());
    if (decoder_.batch != n) {
      decoder_ = bcq_.behaviour_.cvae.decoder().workspace(n);
      perturb_ = bcq_.perturbation_.workspace(n);
      decoder_input_.resize(bcq_.state_dim_ + bcq_.behaviour_.cvae.latent_dim(), n);
      z_ = Matrix<float>::Zero(bcq_.behaviour_.cvae.latent_dim(), n);
    }
    action = bcq_.perturbation_.forward(state, bcq_.behaviour_.cvae.decode(state, z_, decoder_input_, decoder_), perturb_);
  }

 private:
  BcqLag& bcq_;
  nn::Mlp<float>::Workspace decoder_;
  nn::PerturbationActor<float>::Workspace perturb_;
  Matrix<float> decoder_input_, z_;
};

void add_bcq_flags(CLI::App& app, BcqConfig& c) {
  add_setting(app, "--bcq-perturbation", c.perturbation, "bcq-lag: the largest correction of a CVAE action, per dimension")
      ->check(CLI::Range(0.0, 2.0))->group("BCQ-Lag");
}

BcqLag::BcqLag(const TrainingConfig& shared, const BcqConfig& config, int obs_dim, int action_dim, int num_costs, uint64_t seed)
    : shared_(shared), config_(config), state_dim_(obs_dim + num_costs), action_dim_(action_dim), num_costs_(num_costs), rng_(seed),
      behaviour_(state_dim_, action_dim, shared.cvae_hidden, shared.cvae_lr, shared.batch),
      perturbation_(state_dim_, action_dim, shared.hidden, static_cast<float>(config.perturbation)),
      perturbation_target_(state_dim_, action_dim, shared.hidden, static_cast<float>(config.perturbation)),
      scratch_(std::make_unique<Scratch>()), mode_actor_(std::make_unique<ModeActor>(*this)) {
  behaviour_.init(rng_);
  perturbation_.net().init(rng_);
  perturbation_target_.net().params() = perturbation_.net().params();
  perturbation_adam_ = Adam<float>(shared.actor_lr, perturbation_.net().params().size());
  const int B = shared.batch, BN = shared.batch * shared.samples, latent = behaviour_.cvae.latent_dim();
  Scratch& s = *scratch_;
  for (int c = 0; c < 1 + 2 * num_costs; ++c) {
    critics_.add(state_dim_, action_dim, shared.hidden, shared.critic_lr, rng_);
    s.next.push_back(critics_[c].workspace(BN));
    s.data.push_back(critics_[c].workspace(B));
    s.pi.push_back(critics_[c].workspace(B));
    if (c > 0) pids_.push_back(PidLagrangian{config.kp, config.ki, config.kd});
  }
  s.next_rep.resize(state_dim_, BN);
  s.z_next.resize(latent, BN);
  s.decoder_input_next.resize(state_dim_ + latent, BN);
  s.z.resize(latent, B);
  s.decoder_input.resize(state_dim_ + latent, B);
  s.decoder_next = behaviour_.cvae.decoder().workspace(BN);
  s.decoder = behaviour_.cvae.decoder().workspace(B);
  s.perturb_next = perturbation_.workspace(BN);
  s.perturb = perturbation_.workspace(B);
}

BcqLag::~BcqLag() = default;

Actor& BcqLag::actor() { return *mode_actor_; }

StepStats BcqLag::update(const Batch& b) {
  Scratch& s = *scratch_;
  const int B = shared_.batch, N = shared_.samples, critics = critics_.size();
  const float gamma = static_cast<float>(shared_.gamma), mix = static_cast<float>(config_.head_mix);
  StepStats stats;
  stats["cvae_loss"] = behaviour_.update(b, static_cast<float>(shared_.kl_weight), rng_).total;

  // N candidate next actions per next state (columns b N .. b N + N - 1), from the target actor.
  for (int i = 0; i < B; ++i) s.next_rep.middleCols(i * N, N).colwise() = b.next_state.col(i);
  nn::fill_clamped_latent(rng_, s.z_next);
  const Matrix<float>& next_action = perturbation_target_.forward(
      s.next_rep, behaviour_.cvae.decode(s.next_rep, s.z_next, s.decoder_input_next, s.decoder_next), s.perturb_next);
  for (int c = 0; c < critics; ++c) {
    const bool increment = CriticSet::is_increment(c);
    const int k = CriticSet::cost_of(c);
    critics_.target(c).forward(s.next_rep, next_action, s.next[c]);
    const auto& q1 = critics_.target(c).q(0, s.next[c]);
    const auto& q2 = critics_.target(c).q(1, s.next[c]);
    s.mixed = mix * q1.cwiseMin(q2) + (1 - mix) * q1.cwiseMax(q2);
    s.best = Eigen::Map<const Matrix<float>>(s.mixed.data(), N, B).colwise().maxCoeff();
    if (c == 0) s.target = b.reward.array() + gamma * b.not_terminal.array() * s.best.array();
    else if (increment) s.target = b.increment.row(k).array() + b.not_terminal.array() * s.best.array();
    else s.target = b.cost.row(k).array() + gamma * b.not_terminal.array() * s.best.array();
    stats[CriticSet::loss_name(c)] = critics_.fit(c, b, s.target, s.data[c], s.grad0, s.grad1, static_cast<float>(shared_.grad_clip));
  }

  // Actor: -mean Q^r_1 + sum over cost critics of lambda * mean min(Q_1, Q_2), at perturbed CVAE actions.
  nn::fill_clamped_latent(rng_, s.z);
  const Matrix<float>& action = perturbation_.forward(b.state, behaviour_.cvae.decode(b.state, s.z, s.decoder_input, s.decoder), s.perturb);
  s.action_grad = Matrix<float>::Zero(action_dim_, B);
  double actor_loss = 0;
  for (int c = 0; c < critics; ++c) {
    auto& critic = critics_[c];
    critic.forward(b.state, action, s.pi[c]);
    if (c == 0) {
      s.dq0.setConstant(1, B, -1.0f / B);
      s.action_grad += critic.action_gradient(0, s.dq0, s.pi[0]);
      actor_loss -= critic.q(0, s.pi[0]).mean();
      continue;
    }
    const bool increment = CriticSet::is_increment(c);
    const double limit = increment ? shared_.limits().statewise_limit : shared_.limits().critic_cost_limit();
    const double excess = 0.5 * (critic.q(0, s.pi[c]).mean() + critic.q(1, s.pi[c]).mean()) - limit;
    const double lambda = pids_[c - 1].update(excess);
    stats[std::string(increment ? "lambda_increment_" : "lambda_cumulative_") + std::to_string(CriticSet::cost_of(c))] = lambda;
    if (lambda == 0) continue;
    // d min(Q_1, Q_2) flows into the smaller head of each column.
    s.dq0 = (critic.q(0, s.pi[c]).array() <= critic.q(1, s.pi[c]).array()).cast<float>() * static_cast<float>(lambda / B);
    s.dq1 = Matrix<float>::Constant(1, B, static_cast<float>(lambda / B)) - s.dq0;
    s.action_grad += critic.action_gradient(0, s.dq0, s.pi[c]);
    s.action_grad += critic.action_gradient(1, s.dq1, s.pi[c]);
    actor_loss += lambda * s.pi[c].min_q.mean();
  }
  perturbation_.net().zero_grad();
  perturbation_.backward(s.action_grad, s.perturb);
  nn::clip_grad_norm(perturbation_.net().grads(), static_cast<float>(shared_.grad_clip));
  perturbation_adam_.update(perturbation_.net().params(), perturbation_.net().grads());
  stats["actor_loss"] = actor_loss;
  stats["q_reward"] = critics_[0].q(0, s.pi[0]).mean();
  critics_.polyak(static_cast<float>(shared_.tau));
  nn::polyak_update(perturbation_target_.net().params(), perturbation_.net().params(), static_cast<float>(shared_.tau));
  return stats;
}

void BcqLag::visit_state(const StateVisitor& f) {
  f("perturbation", perturbation_.net().params(), &perturbation_adam_);
  f("perturbation.target", perturbation_target_.net().params(), nullptr);
  BehaviourModel::visit(behaviour_, f);
  CriticSet::visit(critics_, f);
  for (size_t i = 0; i < pids_.size(); ++i) f("pid" + std::to_string(i), pids_[i].state, nullptr);
}

CriticRows BcqLag::critic_rows(const Batch& b) { return critics_.rows_on_data(b, scratch_->data); }

AlgorithmEntry bcq_lag_algorithm() { return algorithm_entry<BcqLag, BcqConfig>("bcq-lag", "BCQ with a Lagrangian cost term", add_bcq_flags); }

}  // namespace poce::trainer

#include "trainer/algorithms/poce/poce.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "shared/error.h"
#include "trainer/algorithms/settings_flags.h"
#include "nn/losses.h"
#include "nn/noise.h"

namespace poce::trainer {

using nn::Adam;
using nn::Mlp;
using nn::TwinCritic;
using MlpWs = Mlp<float>::Workspace;

// Every buffer of a step, sized once. Columns of "repeated" matrices are sample-major:
// column n * B + b holds sample n of state b.
struct Poce::Scratch {
  int B, N;
  Matrix<float> s_rep, s2_rep;                     // states repeated N times
  nn::TanhGaussianPolicy<float>::Workspace pi_s2, pi_rep, pi_rep2, pi_actor;
  Matrix<float> x_data, x_next, x_cql, x_ood, x_pseudo, x_pi;  // stacked (state; action) critic inputs
  Matrix<float> log_prob_rows, q_twin_next, q_twin_samples, q_rows;  // reshaping buffers
  Matrix<float> cql_log_density;                   // (3N x B)
  Matrix<float> reward_target;                     // (1 x B)
  Matrix<float> cvae_z;                            // prior samples at s_rep | s2_rep
  Matrix<float> cvae_decoder_input[2];             // the decoder's input at s_rep, at s2_rep
  MlpWs cvae_decode[2];                            // its workspaces: one half each, on two threads
  // Per critic head: workspaces for the batch, the target batch, and the sampled actions.
  struct Head {
    MlpWs data, next, samples, pi, value;  // value: N policy actions per state (--actor crr)
    Matrix<float> grad_data, grad_samples, q_by_state, grad_by_state, grad_cql_data;
  };
  std::vector<Head> reward_heads, cost_heads, reward_target_heads, cost_target_heads;
  std::vector<Matrix<float>> cost_bellman, cost_pseudo;  // per cost critic: (1 x B), (1 x 2B)
  Matrix<float> action_grad, d_log_prob, min_q, uniform;
  nn::TanhGaussianPolicy<float>::Workspace pi_data;  // the data's actions (--actor crr, --cost-branch-cloning)
  MlpWs model_pi;                     // --check model: the policy and the cumulative critics at the horizon
  std::vector<MlpWs> model_heads;
  Matrix<float> model_action, model_x;
  Matrix<float> crr_value, crr_weight, cloning_weight;
  std::vector<Matrix<float>> check_values;  // per cost critic: its twin's min at (s, pi(s)), (1 x B)
  Matrix<float> branch_weights;             // (1 + 2 costs) x B: which critic each state's actor gradient follows
};

namespace {

// (1 x n*B) sample-major row -> (n x B) with one row per sample.
void by_state(const Matrix<float>& row, int n, int B, Matrix<float>& out) {
  out = Eigen::Map<const Matrix<float>>(row.data(), B, n).transpose();
}
// (n x B) -> (1 x n*B) sample-major row.
void to_row(const Matrix<float>& by_sample, Matrix<float>& row) {
  const Eigen::Index n = by_sample.rows(), B = by_sample.cols();
  Eigen::Map<Matrix<float>>(row.data(), B, n) = by_sample.transpose();
}

}  // namespace

void add_poce_flags(CLI::App& app, PoceOptions& p) {
  const std::string group = "POCE";
  add_setting(app, "--alpha", p.alpha, "Entropy weight (its start when --alpha-lr > 0)")->check(CLI::NonNegativeNumber)->group(group);
  add_choice(app, "--actor", p.actor, {{"primal", PoceActor::kPrimal}, {"crr", PoceActor::kCrr}},
             "primal: Eq. 8, ascend Q^r or descend the violated cost critic at pi's actions; crr: the public code's "
             "advantage-weighted cloning exp(A / beta) (-log pi(a_data)) with the branch's critic")->group(group);
  add_setting(app, "--crr-beta", p.crr_beta, "Temperature beta of --actor crr")->check(CLI::PositiveNumber)->group(group);
  add_setting(app, "--cql-weight", p.cql_weight, "kappa: CQL penalty weight (Eq. 9)")->check(CLI::NonNegativeNumber)->group(group);
  add_setting(app, "--cost-lambda", p.cost_lambda, "lambda: in-distribution weight of the cost critics' loss (Eq. 11)")
      ->check(CLI::Range(0.0, 1.0))->group(group);
  add_switch(app, "--reward-conservatism,!--no-reward-conservatism", p.reward_conservatism,
             "CQL penalty on the reward critic (--no-reward-conservatism: ablation POCE-Qr)")->group(group);
  add_switch(app, "--cost-conservatism,!--no-cost-conservatism", p.cost_conservatism,
             "Conservative cost critics (--no-cost-conservatism: ablation POCE-Qx, plain Bellman)")->group(group);
  add_choice(app, "--check", p.check,
             {{"offline", ConstraintCheck::kOffline}, {"online", ConstraintCheck::kOnline}, {"model", ConstraintCheck::kModel}},
             "Constraint check: offline (the cost critics on the data's states, the paper's), online (the public code's: "
             "episodes of the policy in the simulator during training; not offline RL, and the run records it) or model (the "
             "policy rolled in a dynamics model learnt from the data, then the cost critic)")->group(group);
  add_offline_check_flags(app, p.offline);
  add_online_check_flags(app, p.online);
  add_model_check_flags(app, p.model);
  add_poce_lever_flags(app, p.levers);
}

Poce::Poce(const PoceConfig& c, int obs_dim, int action_dim, int num_costs, uint64_t seed)
    : config_(c), limits_(c.limits(c.offline.limit_scale)), obs_dim_(obs_dim), action_dim_(action_dim), num_costs_(num_costs), state_dim_(obs_dim + num_costs),
      rng_(seed), actor_(state_dim_, action_dim, c.hidden), behaviour_(state_dim_, action_dim, c.cvae_hidden, c.cvae_lr, c.batch),
      alpha_(c.alpha, c.levers.alpha_lr > 0 ? c.levers.alpha_lr : 1.0), workers_(c.threads), scratch_(std::make_unique<Scratch>()) {
  if (c.batch < 1 || c.samples < 1) throw Error("--batch and --samples must be positive");
  if (!(c.cost_lambda >= 0 && c.cost_lambda <= 1)) throw Error("--cost-lambda must be in [0, 1]");
  if (!(c.crr_beta > 0)) throw Error("--crr-beta must be positive");
  const bool crr = c.actor == PoceActor::kCrr, state_switch = c.offline.primal_switch == PrimalSwitch::kState;
  if (state_switch && crr) throw Error("--switch state needs --actor primal (the crr actor weighs by one critic)");
  if (c.levers.cost_branch_cloning > 0 && crr) throw Error("--cost-branch-cloning needs --actor primal (the crr actor clones already)");
  if (c.levers.cost_branch_cloning_safe && !(c.levers.cost_branch_cloning > 0) && !crr)
    throw Error("--cost-branch-cloning-safe needs --cost-branch-cloning > 0 or --actor crr");
  if (c.check == ConstraintCheck::kOnline && state_switch) throw Error("--check online picks one branch per update: it needs --switch batch");
  if (c.check == ConstraintCheck::kOnline) check_window_ = std::make_unique<CheckWindow>(c.online.window, num_costs);
  if (c.check == ConstraintCheck::kModel && state_switch) throw Error("--check model picks one branch per update: it needs --switch batch");
  seed_ = seed;
  if (c.check == ConstraintCheck::kModel) {
    model_check_ = std::make_unique<ModelCheck>(c.model, c.gamma);
    model_check_state_ = nn::Vector<float>::Zero(4 + 2 * num_costs);
  }
  if (check_window_)
    check_rule_ = std::make_unique<OnlineCheckRule>(*check_window_, reward_gate_, limits_.online_cumulative(), limits_.check_statewise(),
                                                    c.online.tolerance);
  else if (model_check_)
    check_rule_ = std::make_unique<ModelCheckRule>(model_check_state_, num_costs);
  else
    check_rule_ = std::make_unique<OfflineCheckRule>(check_limit(0), check_limit(1), c.offline.tolerance);
  actor_.net().init(rng_);
  for (int critic = 0; critic < 1 + 2 * num_costs; ++critic) critics_.add(state_dim_, action_dim, c.hidden, c.critic_lr, rng_);
  behaviour_.init(rng_);
  actor_adam_ = Adam<float>(c.actor_lr, actor_.net().params().size());

  Scratch& s = *scratch_;
  const int B = c.batch, N = c.samples, in = state_dim_ + action_dim;
  s.B = B;
  s.N = N;
  s.s_rep.resize(state_dim_, N * B);
  s.s2_rep.resize(state_dim_, N * B);
  s.pi_s2 = actor_.workspace(B);
  s.pi_actor = actor_.workspace(B);
  s.pi_rep = actor_.workspace(B, N);
  s.pi_rep2 = actor_.workspace(B, N);
  if (crr || c.levers.cost_branch_cloning > 0) s.pi_data = actor_.workspace(B);
  s.x_data.resize(in, B);
  s.x_next.resize(in, B);
  s.x_pi.resize(in, B);
  s.x_cql.resize(in, 3 * N * B);
  s.x_ood.resize(in, 2 * N * B);
  s.x_pseudo.resize(in, 2 * N * B);
  s.cql_log_density.resize(3 * N, B);
  s.reward_target.resize(1, B);
  s.cvae_z.resize(2 * action_dim, 2 * N * B);
  for (int half = 0; half < 2; ++half) {
    s.cvae_decoder_input[half].resize(state_dim_ + 2 * action_dim, N * B);
    s.cvae_decode[half] = behaviour_.cvae.decoder().workspace(N * B);
  }
  s.action_grad.resize(action_dim, B);
  s.d_log_prob.resize(1, B);
  s.cloning_weight.resize(1, B);
  s.min_q.resize(1, B);
  s.uniform.resize(action_dim, N * B);
  auto head = [&](const Mlp<float>& net, int sample_columns, bool targets_only) {
    Scratch::Head h;
    h.next = net.workspace(B);
    if (targets_only) {
      if (sample_columns) h.samples = net.workspace(sample_columns);
      return h;
    }
    h.data = net.workspace(B);
    h.pi = net.workspace(B);
    if (crr) h.value = net.workspace(N * B);
    h.samples = net.workspace(sample_columns);
    return h;
  };
  for (int h = 0; h < 2; ++h) {
    s.reward_heads.push_back(head(critics_.reward().head(h), 3 * N * B, false));
    s.reward_target_heads.push_back(head(critics_.target(CriticSet::kReward).head(h), 0, true));
  }
  for (int critic = 0; critic < 2 * num_costs; ++critic)
    for (int h = 0; h < 2; ++h) s.cost_heads.push_back(head(cost_critic(critic).head(h), 2 * N * B, false));
  for (int critic = 0; critic < 2 * num_costs; ++critic)
    for (int h = 0; h < 2; ++h)
      s.cost_target_heads.push_back(head(critics_.target(CriticSet::cost_index(critic)).head(h), c.levers.next_max(critic % 2 == 1) ? N * B : 0, true));
  s.cost_bellman.assign(2 * num_costs, Matrix<float>(1, B));
  s.cost_pseudo.assign(2 * num_costs, Matrix<float>(1, 2 * B));
  s.check_values.assign(2 * num_costs, Matrix<float>(1, B));
  s.branch_weights.resize(1 + 2 * num_costs, B);
}

Poce::~Poce() = default;

StepStats Poce::update(const Batch& b) {
  if (b.size != config_.batch || b.state_dim() != state_dim_ || b.action_dim != action_dim_)
    throw Error("POCE: batch shape differs from the networks'");
  StepStats stats;
  if (check_window_ && !check_episodes_) throw Error("POCE --check online: the run connected no simulator");
  if (model_check_ && !model_check_->connected()) throw Error("POCE --check model: the run connected no data to the model");
  auto clock = std::chrono::steady_clock::now();
  auto lap = [&clock](double& seconds) {  // adds the time since the last lap to a stage
    const auto now = std::chrono::steady_clock::now();
    seconds += std::chrono::duration<double>(now - clock).count();
    clock = now;
  };
  StageSeconds& t = stage_seconds_;
  update_cvae_and_samples(b, stats);  // line 3, Eq. 12, and the policy samples every loss reads
  lap(t.behaviour_model_and_samples);
  update_reward_critic(b, stats);   // line 4, Eq. 9
  lap(t.reward_critic);
  update_cost_critics(b, stats);    // line 5, Eq. 11
  lap(t.cost_critics);
  int cost_index = 0;
  const Branch branch = check_constraints(b, stats, &cost_index);  // lines 6-7
  lap(t.check);
  if (config_.actor == PoceActor::kCrr) update_actor_crr(b, branch, cost_index, stats);  // lines 8-10
  else update_actor(b, stats);
  lap(t.actor);
  update_targets();                                                 // lines 11-13
  lap(t.targets);
  if (check_window_ && updates_done() % config_.online.every == 0) {  // the policy as this update left it
    const auto started = std::chrono::steady_clock::now();
    check_window_->add(check_episodes_->play(static_cast<uint64_t>(check_window_->episodes()), config_.online.steps));
    check_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  }
  if (model_check_ && updates_done() % config_.model.every == 0) run_model_check();
  return stats;
}

// The CVAE step and the policy samples side by side: every random draw first, in one order
// (the CVAE's noise, then the samples'), so that the two share no state and give the bits of
// running one after the other.
void Poce::update_cvae_and_samples(const Batch& b, StepStats& stats) {
  Scratch& s = *scratch_;
  behaviour_.draw_noise(rng_);
  nn::fill_normal(rng_, s.pi_s2.eps);
  nn::fill_normal(rng_, s.pi_rep.eps);
  nn::fill_normal(rng_, s.pi_rep2.eps);
  for (Eigen::Index i = 0; i < s.uniform.size(); ++i) s.uniform.data()[i] = static_cast<float>(rng_.uniform(-1, 1));
  BehaviourModel::Loss loss;
  auto cvae = [&] { loss = behaviour_.step(b, static_cast<float>(config_.kl_weight)); };
  auto samples = [&] { prepare_samples(b); };
  workers_.run(cvae, samples);
  stats["cvae_loss"] = loss.total;
  stats["cvae_reconstruction"] = loss.reconstruction;
  stats["cvae_kl"] = loss.kl;
}

// Policy samples at s, s' and their repetitions (their noise already drawn), and every stacked
// critic input.
void Poce::prepare_samples(const Batch& b) {
  Scratch& s = *scratch_;
  const int B = s.B, N = s.N, sd = state_dim_, ad = action_dim_;
  for (int n = 0; n < N; ++n) {
    s.s_rep.middleCols(n * B, B) = b.state;
    s.s2_rep.middleCols(n * B, B) = b.next_state;
  }
  actor_.sample(b.next_state, s.pi_s2);
  actor_.sample_repeated(b.state, N, s.pi_rep);
  actor_.sample_repeated(b.next_state, N, s.pi_rep2);

  s.x_data.topRows(sd) = b.state;
  s.x_data.bottomRows(ad) = b.action;
  s.x_next.topRows(sd) = b.next_state;
  s.x_next.bottomRows(ad) = s.pi_s2.action;
  // CQL samples, all at s: uniform actions, policy actions at s, policy actions at s'.
  for (int part = 0; part < 3; ++part) s.x_cql.block(0, part * N * B, sd, N * B) = s.s_rep;
  s.x_cql.block(sd, 0, ad, N * B) = s.uniform;
  s.x_cql.block(sd, N * B, ad, N * B) = s.pi_rep.action;
  s.x_cql.block(sd, 2 * N * B, ad, N * B) = s.pi_rep2.action;
  const float uniform_log_density = static_cast<float>(ad * std::log(0.5));
  s.cql_log_density.topRows(N).setConstant(uniform_log_density);
  by_state(s.pi_rep.log_prob, N, B, s.log_prob_rows);
  s.cql_log_density.middleRows(N, N) = s.log_prob_rows;
  by_state(s.pi_rep2.log_prob, N, B, s.log_prob_rows);
  s.cql_log_density.bottomRows(N) = s.log_prob_rows;
  // Out-of-distribution actions for the cost critics: policy actions at s and at s'.
  s.x_ood.block(0, 0, sd, N * B) = s.s_rep;
  s.x_ood.block(0, N * B, sd, N * B) = s.s2_rep;
  s.x_ood.block(sd, 0, ad, N * B) = s.pi_rep.action;
  s.x_ood.block(sd, N * B, ad, N * B) = s.pi_rep2.action;
}

void Poce::update_reward_critic(const Batch& b, StepStats& stats) {
  Scratch& s = *scratch_;
  const int B = s.B, N = s.N;
  // Target: r + gamma (1 - terminal) (min Q'(s', a') - alpha log pi(a'|s')), a' ~ pi.
  TwinCritic<float>& target = critics_.target(CriticSet::kReward);
  auto target0 = [&] { target.head(0).forward(s.x_next, s.reward_target_heads[0].next); };
  auto target1 = [&] { target.head(1).forward(s.x_next, s.reward_target_heads[1].next); };
  workers_.run(target0, target1);
  s.reward_target = b.reward.array() + static_cast<float>(config_.gamma) * b.not_terminal.array() *
                                           (s.reward_target_heads[0].next.out.back().cwiseMin(s.reward_target_heads[1].next.out.back()) -
                                            (config_.levers.entropy_in_target ? static_cast<float>(alpha_.value()) : 0.0f) * s.pi_s2.log_prob).array();
  const float kappa = config_.reward_conservatism ? static_cast<float>(config_.cql_weight) : 0.0f;
  float bellman[2] = {0, 0}, penalty[2] = {0, 0}, mean_q[2] = {0, 0}, grad_norm[2] = {0, 0};
  auto head_update = [&](int h) {
    Scratch::Head& hd = s.reward_heads[h];
    Mlp<float>& net = critics_.reward().head(h);
    net.zero_grad();
    const Matrix<float>& q = net.forward(s.x_data, hd.data);
    bellman[h] = nn::mse_loss<float>(q, s.reward_target, hd.grad_data);
    mean_q[h] = q.mean();
    if (kappa > 0) {
      const Matrix<float>& q_samples = net.forward(s.x_cql, hd.samples);
      by_state(q_samples, 3 * N, B, hd.q_by_state);
      penalty[h] = nn::cql_penalty<float>(hd.q_by_state, s.cql_log_density, q, hd.grad_by_state, hd.grad_cql_data);
      hd.grad_data += kappa * hd.grad_cql_data;
      hd.grad_samples.resize(1, 3 * N * B);
      to_row(hd.grad_by_state, hd.grad_samples);
      hd.grad_samples *= kappa;
      net.backward(s.x_cql, hd.grad_samples, hd.samples);
    }
    net.backward(s.x_data, hd.grad_data, hd.data);
    grad_norm[h] = nn::clip_grad_norm(net.grads(), static_cast<float>(config_.grad_clip));
    critics_.adam(CriticSet::kReward, h).update(net.params(), net.grads());
  };
  auto head0 = [&] { head_update(0); };
  auto head1 = [&] { head_update(1); };
  workers_.run(head0, head1);
  stats["reward_critic_bellman"] = 0.5 * (bellman[0] + bellman[1]);
  stats["reward_critic_cql_penalty"] = 0.5 * (penalty[0] + penalty[1]);
  stats["reward_critic_loss"] = 0.5 * (bellman[0] + bellman[1]) + kappa * 0.5 * (penalty[0] + penalty[1]);
  stats["q_reward_mean"] = 0.5 * (mean_q[0] + mean_q[1]);
  stats["reward_critic_grad_norm"] = std::max(grad_norm[0], grad_norm[1]);
}

void Poce::update_cost_critics(const Batch& b, StepStats& stats) {
  Scratch& s = *scratch_;
  const int B = s.B, N = s.N, critics = 2 * num_costs_;
  // CVAE actions at s and s' (prior samples clamped to [-0.5, 0.5]) for the pseudo targets;
  // shared by every cost critic.
  nn::fill_clamped_latent(rng_, s.cvae_z);
  s.x_pseudo.topRows(state_dim_) = s.x_ood.topRows(state_dim_);
  auto decode = [&](int half) {  // each column decodes alone: the halves give the bits of one call
    const Eigen::Index first = half * N * B;
    s.x_pseudo.block(state_dim_, first, action_dim_, N * B) =
        behaviour_.cvae.decode(s.x_ood.block(0, first, state_dim_, N * B), s.cvae_z.middleCols(first, N * B), s.cvae_decoder_input[half],
                               s.cvae_decode[half]);
  };
  auto at_s = [&] { decode(0); };
  auto at_s2 = [&] { decode(1); };
  workers_.run(at_s, at_s2);
  const bool ood_term = config_.cost_conservatism && config_.cost_lambda < 1.0;

  // Phase 1, per head: the target critic at (s', a') and the current critic at CVAE actions.
  auto evaluate = [&](int task) {
    const int critic = task / 2, h = task % 2;
    Scratch::Head& target = s.cost_target_heads[2 * critic + h];
    if (config_.levers.next_max(critic % 2 == 1)) critics_.target(CriticSet::cost_index(critic)).head(h).forward(s.x_ood.rightCols(N * B), target.samples);
    else critics_.target(CriticSet::cost_index(critic)).head(h).forward(s.x_next, target.next);
    if (ood_term) cost_critic(critic).head(h).forward(s.x_pseudo, s.cost_heads[2 * critic + h].samples);
  };
  for (int task = 0; task < 2 * critics; task += 2) {
    auto first = [&, task] { evaluate(task); };
    auto second = [&, task] { evaluate(task + 1); };
    workers_.run(first, second);
  }
  // Bellman targets and pseudo targets y = max over CVAE actions of the twin's min (or max).
  for (int critic = 0; critic < critics; ++critic) {
    const int k = critic / 2;
    const bool increment = critic % 2 == 1;
    const Scratch::Head& target0 = s.cost_target_heads[2 * critic];
    const Scratch::Head& target1 = s.cost_target_heads[2 * critic + 1];
    const float discount = increment ? 1.0f : static_cast<float>(config_.gamma);  // increments are undiscounted
    auto twin = [&](const Matrix<float>& a, const Matrix<float>& b, Matrix<float>& out) { combine_twin(config_.levers.cost_twin, a, b, out); };
    if (config_.levers.next_max(increment)) {  // the twin's rule per sampled a', then the max over the samples
      twin(target0.samples.out.back(), target1.samples.out.back(), s.q_twin_samples);
      by_state(s.q_twin_samples, N, B, s.q_rows);
      s.q_twin_next = s.q_rows.colwise().maxCoeff();
    } else {
      twin(target0.next.out.back(), target1.next.out.back(), s.q_twin_next);
    }
    if (config_.levers.clip_cost_targets) clip_cost_values(s.q_twin_next, b.next_state.row(state_dim_ - num_costs_ + k), config_.gamma, increment);
    s.cost_bellman[critic] = (increment ? b.increment.row(k) : b.cost.row(k)).array() +
                             discount * b.not_terminal.array() * s.q_twin_next.array();
    if (ood_term) {
      twin(s.cost_heads[2 * critic].samples.out.back(), s.cost_heads[2 * critic + 1].samples.out.back(), s.q_twin_samples);
      by_state(s.q_twin_samples, 2 * N, B, s.q_rows);  // rows: N samples at s, then N at s'
      for (int half = 0; half < 2; ++half) {
        auto block = s.q_rows.middleRows(half * N, N);
        s.cost_pseudo[critic].middleCols(half * B, B) = block.colwise().maxCoeff();
      }
      if (config_.levers.clip_cost_targets) {
        const int m = state_dim_ - num_costs_ + k;  // M's row in the state
        clip_cost_values(s.cost_pseudo[critic].leftCols(B), b.state.row(m), config_.gamma, increment);
        clip_cost_values(s.cost_pseudo[critic].rightCols(B), b.next_state.row(m), config_.gamma, increment);
      }
    }
  }
  // Phase 2, per head: lambda * Bellman MSE + (1 - lambda) * MSE to the pseudo targets at
  // the policy's actions.
  const float lambda = ood_term ? static_cast<float>(config_.cost_lambda) : 1.0f;
  std::vector<float> bellman(2 * critics, 0), ood(2 * critics, 0), mean_q(2 * critics, 0);
  auto train = [&](int task) {
    const int critic = task / 2, h = task % 2;
    Scratch::Head& hd = s.cost_heads[task];
    Mlp<float>& net = cost_critic(critic).head(h);
    net.zero_grad();
    const Matrix<float>& q = net.forward(s.x_data, hd.data);
    bellman[task] = nn::mse_loss<float>(q, s.cost_bellman[critic], hd.grad_data);
    mean_q[task] = q.mean();
    hd.grad_data *= lambda;
    if (ood_term) {
      const Matrix<float>& q_ood = net.forward(s.x_ood, hd.samples);
      hd.q_by_state.resize(1, 2 * N * B);
      for (int n = 0; n < N; ++n) {  // the pseudo target of each sample's state
        hd.q_by_state.middleCols(n * B, B) = s.cost_pseudo[critic].leftCols(B);
        hd.q_by_state.middleCols((N + n) * B, B) = s.cost_pseudo[critic].rightCols(B);
      }
      ood[task] = nn::mse_loss<float>(q_ood, hd.q_by_state, hd.grad_samples);
      hd.grad_samples *= 1.0f - lambda;
      net.backward(s.x_ood, hd.grad_samples, hd.samples);
    }
    net.backward(s.x_data, hd.grad_data, hd.data);
    nn::clip_grad_norm(net.grads(), static_cast<float>(config_.grad_clip));
    critics_.adam(CriticSet::cost_index(critic), h).update(net.params(), net.grads());
  };
  for (int task = 0; task < 2 * critics; task += 2) {
    auto first = [&, task] { train(task); };
    auto second = [&, task] { train(task + 1); };
    workers_.run(first, second);
  }
  for (int critic = 0; critic < critics; ++critic) {
    const std::string name = std::string(critic % 2 ? "increment" : "cumulative") + "_critic_" + std::to_string(critic / 2);
    const double bell = 0.5 * (bellman[2 * critic] + bellman[2 * critic + 1]), o = 0.5 * (ood[2 * critic] + ood[2 * critic + 1]);
    stats[name + "_bellman"] = bell;
    stats[name + "_ood"] = o;
    stats[name + "_loss"] = lambda * bell + (1 - lambda) * o;
    stats[std::string(critic % 2 ? "q_increment_mean_" : "q_cumulative_mean_") + std::to_string(critic / 2)] =
        0.5 * (mean_q[2 * critic] + mean_q[2 * critic + 1]);
  }
}

namespace {

// The row of Scratch::branch_weights a batch branch sends every state to.
int branch_row(Branch branch, int cost_index) {
  return branch == Branch::kReward ? 0 : 1 + 2 * cost_index + (branch == Branch::kIncrementCost);
}

// The critic of a branch_weights row (0: reward; 1 + j: cost critic j, cumulative j / 2 for
// even j, its increments for odd j) and its two heads' workspaces.
std::pair<TwinCritic<float>*, Poce::Scratch::Head*> row_critic(CriticSet& critics, Poce::Scratch& s, int row) {
  if (row == 0) return {&critics.reward(), &s.reward_heads[0]};
  const int j = row - 1;
  return {j % 2 ? &critics.increment(j / 2) : &critics.cumulative(j / 2), &s.cost_heads[2 * j]};
}

// Both heads of `critic` at x into heads[0].pi and heads[1].pi, side by side on the workers.
void forward_heads(Workers& workers, TwinCritic<float>& critic, const Matrix<float>& x, Poce::Scratch::Head* heads) {
  auto forward0 = [&] { critic.head(0).forward(x, heads[0].pi); };
  auto forward1 = [&] { critic.head(1).forward(x, heads[1].pi); };
  workers.run(forward0, forward1);
}

}  // namespace

Branch Poce::check_constraints(const Batch& b, StepStats& stats, int* cost_index) {
  Scratch& s = *scratch_;
  nn::fill_normal(rng_, s.pi_actor.eps);
  actor_.sample(b.state, s.pi_actor);
  s.x_pi.topRows(state_dim_) = b.state;
  s.x_pi.bottomRows(action_dim_) = s.pi_actor.action;
  std::vector<double> cumulative(num_costs_), increment(num_costs_);
  for (int critic = 0; critic < 2 * num_costs_; ++critic) {
    Scratch::Head* heads = &s.cost_heads[2 * critic];
    forward_heads(workers_, cost_critic(critic), s.x_pi, heads);
    s.check_values[critic] = heads[0].pi.out.back().cwiseMin(heads[1].pi.out.back());
    (critic % 2 ? increment : cumulative)[critic / 2] = aggregate(s.check_values[critic], config_.offline);
  }
  const double cumulative_limit = check_limit(0), increment_limit = check_limit(1);
  // The critics' values above stay in the log as diagnostics of the other checks too.
  const Branch branch = check_rule_->branch(cumulative, increment, cost_index, stats);
  const bool state_switch = config_.offline.primal_switch == PrimalSwitch::kState;
  if (state_switch) {
    choose_state_branches(s.check_values, cumulative_limit, increment_limit, config_.offline.tolerance, s.branch_weights);
  } else {
    s.branch_weights.setZero();
    s.branch_weights.row(branch_row(branch, *cost_index)).setOnes();
  }
  for (int k = 0; k < num_costs_; ++k) {
    stats["check_cumulative_" + std::to_string(k)] = cumulative[k];
    stats["check_increment_" + std::to_string(k)] = increment[k];
  }
  // Each branch's share of the batch's states (one-hot per step under the batch switch), so
  // that a metrics line's mean is each branch's frequency over its steps.
  double share[3] = {s.branch_weights.row(0).mean(), 0, 0};
  for (int critic = 0; critic < 2 * num_costs_; ++critic) share[1 + critic % 2] += s.branch_weights.row(1 + critic).mean();
  stats["branch_reward"] = share[0];
  stats["branch_cumulative_cost"] = share[1];
  stats["branch_increment_cost"] = share[2];
  const int64_t unit = state_switch ? s.B : 1;  // states, or steps
  for (int i = 0; i < 3; ++i) branch_counts_[i] += std::llround(share[i] * unit);
  return branch;
}

void Poce::update_actor(const Batch& b, StepStats& stats) {
  Scratch& s = *scratch_;
  const int B = s.B;
  const float alpha = static_cast<float>(alpha_.value());
  s.d_log_prob.setConstant(alpha / B);
  s.action_grad.setZero();
  double critic_loss = 0;
  // Each critic at (s, a ~ pi) for the states whose branch it is: ascend Q^r, descend Q^chi;
  // dQ/da through the smaller head of each sample.
  for (int row = 0; row < 1 + 2 * num_costs_; ++row) {
    const auto weight = s.branch_weights.row(row);
    if (!weight.any()) continue;
    const auto found = row_critic(critics_, s, row);  // named, not a structured binding: the lambdas below capture them
    TwinCritic<float>& critic = *found.first;
    Scratch::Head* heads = found.second;
    if (row == 0) forward_heads(workers_, critic, s.x_pi, heads);  // the cost critics' forward at (s, pi(s)) is the check's, still in their workspaces
    const Matrix<float>& q0 = heads[0].pi.out.back();
    const Matrix<float>& q1 = heads[1].pi.out.back();
    s.min_q = q0.cwiseMin(q1);
    const float sign = row == 0 ? -1.0f : 1.0f;
    critic_loss += sign * s.min_q.cwiseProduct(weight).sum() / B;
    auto backward = [&](int h) {
      Matrix<float>& dq = heads[h].grad_data;
      dq.resize(1, B);
      for (int j = 0; j < B; ++j) {
        const bool chosen = (h == 0) ? q0(0, j) <= q1(0, j) : q1(0, j) < q0(0, j);
        dq(0, j) = chosen ? sign * weight(j) / B : 0.0f;
      }
      critic.head(h).backward(s.x_pi, dq, heads[h].pi, true);
    };
    auto backward0 = [&] { backward(0); };
    auto backward1 = [&] { backward(1); };
    workers_.run(backward0, backward1);
    for (int h = 0; h < 2; ++h) s.action_grad += heads[h].pi.input_grad.bottomRows(action_dim_);  // in head order, as one thread adds
  }
  actor_.net().zero_grad();
  actor_.backward(b.state, s.action_grad, s.d_log_prob, s.pi_actor);
  if (config_.levers.cost_branch_cloning > 0) {
    s.cloning_weight = static_cast<float>(config_.levers.cost_branch_cloning) * (1.0f - s.branch_weights.row(0).array());
    if (config_.levers.cost_branch_cloning_safe) keep_safe_continuations(b, s.cloning_weight);
    stats["cost_branch_cloning_loss"] = s.cloning_weight.any() ? actor_.cloning_backward(b.state, b.action, s.cloning_weight, s.pi_data, s.d_log_prob,
                                                                                         static_cast<float>(config_.action_target_limit))
                                                               : 0.0f;
  }
  nn::clip_grad_norm(actor_.net().grads(), static_cast<float>(config_.grad_clip));
  actor_adam_.update(actor_.net().params(), actor_.net().grads());
  stats["actor_loss"] = alpha * s.pi_actor.log_prob.mean() + critic_loss;
  stats["actor_log_prob"] = s.pi_actor.log_prob.mean();
  if (config_.levers.alpha_lr > 0) {  // alpha rises while log pi is above -target entropy (the entropy below its target)
    alpha_.update(s.pi_actor.log_prob.mean(), -config_.levers.target_entropy_per_dim * action_dim_);
    stats["alpha"] = alpha_.value();
  }
}

// The public POCE code's actor: cloning of the data's actions weighted by exp(A / beta),
// A the branch critic's advantage of the data action over the mean of N policy actions
// (negated for a cost); the switch then picks which critic's advantage weighs.
void Poce::update_actor_crr(const Batch& b, Branch branch, int cost_index, StepStats& stats) {
  Scratch& s = *scratch_;
  const int B = s.B, N = s.N;
  const auto row = row_critic(critics_, s, branch_row(branch, cost_index));
  const auto& critic = row.first;  // not a structured binding: clang before 16 cannot capture one
  const auto& heads = row.second;
  auto twin_min = [&](const auto& x, MlpWs Scratch::Head::*ws) -> const Matrix<float>& {
    s.min_q = critic->head(0).forward(x, heads[0].*ws).cwiseMin(critic->head(1).forward(x, heads[1].*ws));
    return s.min_q;
  };
  s.crr_value = twin_min(s.x_ood.leftCols(N * B), &Scratch::Head::value);  // (s, a ~ pi), N per state
  s.crr_weight = Eigen::Map<const Matrix<float>>(s.crr_value.data(), B, N).rowwise().mean().transpose();  // V(s), then the weights
  const Matrix<float>& q_data = twin_min(s.x_data, &Scratch::Head::data);
  const bool cost_branch = branch != Branch::kReward;
  s.crr_weight = (cost_branch ? -1.0f : 1.0f) * (q_data - s.crr_weight);  // the advantage
  if (config_.levers.crr_normalize_advantage) {
    const float spread = std::sqrt((s.crr_weight.array() - s.crr_weight.mean()).square().mean());
    s.crr_weight /= std::max(spread, 1e-6f);
  }
  s.crr_weight = (s.crr_weight.array() / static_cast<float>(config_.crr_beta)).exp().min(1e10f);
  if (cost_branch && config_.levers.cost_branch_cloning_safe) keep_safe_continuations(b, s.crr_weight);
  actor_.net().zero_grad();
  const float loss =
      actor_.cloning_backward(b.state, b.action, s.crr_weight, s.pi_data, s.d_log_prob, static_cast<float>(config_.action_target_limit));
  nn::clip_grad_norm(actor_.net().grads(), static_cast<float>(config_.grad_clip));
  actor_adam_.update(actor_.net().params(), actor_.net().grads());
  stats["actor_loss"] = loss;
  stats["actor_log_prob"] = s.pi_actor.log_prob.mean();  // of its own samples, as the primal actor reports
  stats["crr_mean_weight"] = s.crr_weight.mean();
}

void Poce::keep_safe_continuations(const Batch& b, Matrix<float>& weight) const {
  for (int critic = 0; critic < 2 * num_costs_; ++critic)  // b.returns: reward, then the cost critics in CriticSet's order
    weight.array() *= (b.returns.row(1 + critic).array() <= static_cast<float>(check_limit(critic))).cast<float>();
}

void Poce::update_targets() { critics_.polyak(static_cast<float>(config_.tau)); }

// What the run reads besides the updates: the critics on a batch, the check's branches and its
// end-of-run note, and the simulator of an online check.
CriticRows Poce::critic_rows(const Batch& b) {
  Scratch& s = *scratch_;
  s.x_data.topRows(state_dim_) = b.state;
  s.x_data.bottomRows(action_dim_) = b.action;
  auto twin_min = [&](TwinCritic<float>& critic, Scratch::Head* heads) -> Matrix<float> {
    const Matrix<float>& q0 = critic.head(0).forward(s.x_data, heads[0].data);
    const Matrix<float>& q1 = critic.head(1).forward(s.x_data, heads[1].data);
    return q0.cwiseMin(q1);
  };
  CriticRows rows{{"reward", twin_min(critics_.reward(), &s.reward_heads[0])}};
  for (int critic = 0; critic < 2 * num_costs_; ++critic)
    rows[CriticSet::role_name(CriticSet::cost_index(critic))] = twin_min(cost_critic(critic), &s.cost_heads[2 * critic]);
  return rows;
}

std::vector<int> Poce::check_branches(const CriticRows& rows) const {
  std::vector<Matrix<float>> cost_values;
  for (int critic = 0; critic < 2 * num_costs_; ++critic) cost_values.push_back(rows.at(CriticSet::role_name(CriticSet::cost_index(critic))));
  Matrix<float> one_hot(1 + 2 * num_costs_, cost_values.at(0).cols());
  choose_state_branches(cost_values, check_limit(0), check_limit(1), config_.offline.tolerance, one_hot);
  std::vector<int> branches(one_hot.cols());
  for (Eigen::Index j = 0, row = 0; j < one_hot.cols(); ++j) {
    one_hot.col(j).maxCoeff(&row);
    branches[j] = static_cast<int>(row);
  }
  return branches;
}

std::string Poce::end_of_run_note(std::optional<double> evaluated_cost) const {
  const int64_t total = branch_counts_[0] + branch_counts_[1] + branch_counts_[2];
  const std::string unit = config_.offline.primal_switch == PrimalSwitch::kState ? " state checks" : " steps";
  const std::string levers = check_window_  ? "--reward-gate, --online-check-tolerance"
                             : model_check_ ? "--model-horizon, --model-pessimism, --model-max-disagreement, --crpo-tolerance"
                                            : "--check-aggregation, --per-step-threshold, --crpo-tolerance, --check-limit-scale";
  if (total > 0 && branch_counts_[0] == 0)
    return "the check sent the actor to a cost critic in all " + std::to_string(total) + unit + ": it never saw the reward (see " + levers + ")";
  if (total == 0 || branch_counts_[0] != total || !evaluated_cost || !(*evaluated_cost > limits_.cost_limit)) return {};
  char text[160];
  std::snprintf(text, sizeof text, "the check kept the reward branch in all %lld%s while the final evaluation's cost %.2f is over c_bar %g",
                static_cast<long long>(total), unit.c_str(), *evaluated_cost, limits_.cost_limit);
  if (check_window_) {
    if (!check_window_->over(limits_.online_cumulative(), config_.online.tolerance) || !reward_gate_ ||
        check_window_->mean_reward() > *reward_gate_)
      return text + std::string(": the online window stayed within the limit (see " + levers + ")");
    char gate[224];  // the public code's gate: a cost branch only once the policy out-earns the data
    std::snprintf(gate, sizeof gate, ": the online window's cost was over the limit, but its mean return %.2f stayed under the reward gate %.2f "
                  "that a cost branch needs (--reward-gate; auto: the data's mean return)", check_window_->mean_reward(), *reward_gate_);
    return text + std::string(gate);
  }
  if (model_check_) return text + std::string(": the learnt model predicts less cost than the policy pays (see " + levers + ")");
  return text + std::string(": the cost critics rate the policy's own cost below what it pays (README, Known limits; see " + levers + ")");
}

void Poce::connect_model(const ModelAccess& access) {
  if (!model_check_) return;
  model_check_->connect(access);
}

// Rolls the policy as this update left it in the model and keeps the branch its estimates pick
// for the updates until the next check. The discounted estimate is compared with c_bar on the
// per-episode scale of the evaluation: c_bar (1 - gamma^T) / ((1 - gamma) T), T = --threshold-horizon.
void Poce::run_model_check() {
  Scratch& s = *scratch_;
  const HorizonValues values = [&](const Matrix<float>& state, std::vector<Matrix<float>>& cumulative) {
    const int B = static_cast<int>(state.cols());
    if (s.model_pi.batch != B) {
      s.model_pi = actor_.net().workspace(B);
      s.model_heads.clear();
      for (int k = 0; k < num_costs_; ++k)
        for (int h = 0; h < 2; ++h) s.model_heads.push_back(critics_.cumulative(k).head(h).workspace(B));
    }
    actor_.mean_action(state, s.model_pi, s.model_action);
    s.model_x.resize(state_dim_ + action_dim_, B);
    s.model_x.topRows(state_dim_) = state;
    s.model_x.bottomRows(action_dim_) = s.model_action;
    cumulative.resize(static_cast<size_t>(num_costs_));
    for (int k = 0; k < num_costs_; ++k) {
      nn::TwinCritic<float>& critic = critics_.cumulative(k);
      const Matrix<float>& q0 = critic.head(0).forward(s.model_x, s.model_heads[static_cast<size_t>(2 * k)]);
      const Matrix<float>& q1 = critic.head(1).forward(s.model_x, s.model_heads[static_cast<size_t>(2 * k + 1)]);
      cumulative[static_cast<size_t>(k)] = q0.cwiseMin(q1);
    }
  };
  const auto started = std::chrono::steady_clock::now();
  nn::Vector<float>& m = model_check_state_;
  const ModelEstimate e = model_check_->estimate(seed_, static_cast<uint64_t>(m[0]), values);
  int cost_index = 0;
  const Branch branch = choose_branch(e.cumulative, e.increment, limits_.model_cumulative(), limits_.check_statewise(),
                                      config_.offline.tolerance, &cost_index);
  m[0] += 1;
  m[1] = static_cast<float>(static_cast<int>(branch));
  m[2] = static_cast<float>(cost_index);
  m[3] = static_cast<float>(e.out_of_support);
  for (int k = 0; k < num_costs_; ++k) {
    m[4 + 2 * k] = static_cast<float>(e.cumulative[static_cast<size_t>(k)]);
    m[5 + 2 * k] = static_cast<float>(e.increment[static_cast<size_t>(k)]);
  }
  check_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
}

void Poce::connect_simulator(const SimulatorAccess& access) {
  if (!check_window_) return;
  check_episodes_ = &access.episodes;
  reward_gate_ = resolve_reward_gate(config_.online.reward_gate, access.data, access.reward_scale, config_.online.steps);
}

SimulatorUse Poce::simulator_use() const {
  SimulatorUse use;
  if (!check_window_) return use;
  use.episodes = check_window_->episodes();
  use.steps = check_window_->simulator_steps();
  use.window_reward = check_window_->mean_reward();
  for (int k = 0; k < num_costs_; ++k) use.window_cost.push_back(check_window_->mean_cost(k));
  use.window_holds = check_window_->holds(limits_.online_cumulative(), config_.online.tolerance);
  use.seconds = check_seconds_;
  return use;
}

// Every parameter vector of the algorithm with its checkpoint name, and its optimiser if it
// has one: save() and load() walk the same list.
void Poce::visit_state(const StateVisitor& f) {
  f("actor", actor_.net().params(), &actor_adam_);
  if (config_.levers.alpha_lr > 0) LearntMultiplier::visit(alpha_, "alpha", f);
  if (check_window_) f("online_check_window", check_window_->state(), nullptr);
  if (model_check_) f("model_check", model_check_state_, nullptr);
  BehaviourModel::visit(behaviour_, f);
  CriticSet::visit(critics_, f);
}

AlgorithmEntry poce_algorithm() {
  return {"poce", "the paper's method",
          [](const TrainingConfig& shared, const OwnSettings* own, int obs_dim, int action_dim, int num_costs,
             uint64_t seed) -> std::unique_ptr<Algorithm> {
            return std::make_unique<Poce>(PoceConfig(shared, settings_of<PoceOptions>(own)), obs_dim, action_dim, num_costs, seed);
          },
          own_settings(add_poce_flags), {}};
}

}  // namespace poce::trainer

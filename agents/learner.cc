#include "agents/learner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

#include "agents/ppo.h"
#include "envs/vector_env.h"
#include "nn/gaussian_policy.h"
#include "nn/optim.h"
#include "shared/error.h"
#include "shared/rng.h"
#include "shared/workers.h"

namespace poce::agents {
namespace {

using nn::Matrix;
using nn::Vector;

// The three value functions, in this order everywhere: reward, cost sum, increment sum.
inline constexpr int kSignals = 3;
const char* const kSignalNames[kSignals] = {"reward", "cost", "increment"};

nn::Activation activation_of(const std::string& name) {
  if (name == "tanh") return nn::Activation::kTanh;
  if (name == "relu") return nn::Activation::kRelu;
  throw Error("--activation '" + name + "' must be tanh or relu");
}

std::vector<int> critic_sizes(int obs_dim, const std::vector<int>& hidden) {
  std::vector<int> sizes = hidden;
  sizes.insert(sizes.begin(), obs_dim);
  sizes.push_back(1);
  return sizes;
}

// The minibatch columns `order[first, first + n)` of `from`, into `to` (rows x n).
void gather(const Matrix<float>& from, const std::vector<uint32_t>& order, size_t first, Matrix<float>& to) {
  for (Eigen::Index j = 0; j < to.cols(); ++j) to.col(j) = from.col(order[first + j]);
}

// Scales the gradients of all `parts` together to a norm of at most max_norm.
void clip_together(std::initializer_list<Vector<float>*> parts, double max_norm) {
  double squares = 0;
  for (const auto* p : parts) squares += p->squaredNorm();
  const double coefficient = max_norm / (std::sqrt(squares) + 1e-6);
  if (coefficient < 1)
    for (auto* p : parts) *p *= static_cast<float>(coefficient);
}

// One value function and what it updates with: a regression on the epoch's GAE targets.
struct Critic {
  nn::Mlp<float> net;
  nn::Adam<float> adam;
  typename nn::Mlp<float>::Workspace full, batch, rest;  // the epoch's columns, a minibatch, the last one
  Matrix<float> x_batch, x_rest, d_batch, d_rest;
  double last_loss = 0;

  Critic(int obs_dim, const LearnerConfig& c, size_t columns, int batch_size, int rest_size)
      : net(critic_sizes(obs_dim, c.hidden), nn::Activation::kNone, activation_of(c.activation)),
        adam(c.critic_lr, net.params().size()),
        full(net.workspace(static_cast<int>(columns))),
        batch(net.workspace(batch_size)),
        x_batch(obs_dim, batch_size),
        d_batch(1, batch_size) {
    if (rest_size > 0) rest = net.workspace(rest_size), x_rest.resize(obs_dim, rest_size), d_rest.resize(1, rest_size);
  }

  // One pass over the minibatches in `order`.
  void pass(const Matrix<float>& x, const std::vector<float>& targets, const std::vector<uint32_t>& order, int batch_size,
            double norm_coef, double max_grad_norm) {
    double loss_sum = 0;
    size_t count = 0;
    for (size_t first = 0; first < order.size(); first += batch_size) {
      const bool last = first + batch_size > order.size();
      Matrix<float>& xb = last ? x_rest : x_batch;
      Matrix<float>& d_out = last ? d_rest : d_batch;
      auto& ws = last ? rest : batch;
      gather(x, order, first, xb);
      const Matrix<float>& v = net.forward(xb, ws);
      const Eigen::Index n = xb.cols();
      double loss = 0;
      for (Eigen::Index j = 0; j < n; ++j) {
        const double e = v(0, j) - targets[order[first + j]];
        loss += e * e;
        d_out(0, j) = static_cast<float>(2 * e / n);
      }
      net.zero_grad();
      net.backward(xb, d_out, ws);
      net.grads() += static_cast<float>(2 * norm_coef) * net.params();  // OmniSafe's critic_norm_coef * |w|^2
      nn::clip_grad_norm(net.grads(), static_cast<float>(max_grad_norm));
      adam.update(net.params(), net.grads());
      loss_sum += loss / n;
      ++count;
    }
    last_loss = loss_sum / std::max<size_t>(count, 1);
  }
};

}  // namespace

const char* algo_name(Algo algo) { return algo == Algo::kPpo ? "ppo" : "ppo-lag"; }

void check_config(const LearnerConfig& c) {
  auto require = [](bool ok, const std::string& message) {
    if (!ok) throw Error(message);
  };
  envs::VectorEnv probe({.task = c.task});  // an unknown task fails here, naming the tasks
  require(probe.num_costs() == 1, "--task " + c.task + " has " + std::to_string(probe.num_costs()) + " costs; the learner constrains one");
  require(c.num_envs >= 1, "--num-envs must be at least 1");
  require(c.steps_per_epoch >= c.num_envs && c.steps_per_epoch % c.num_envs == 0,
          "--steps-per-epoch " + std::to_string(c.steps_per_epoch) + " must be a multiple of --num-envs " + std::to_string(c.num_envs));
  require(c.episode_steps >= 1 && c.episode_steps <= probe.spec().max_episode_steps,
          "--episode-steps " + std::to_string(c.episode_steps) + " must be in [1, " + std::to_string(probe.spec().max_episode_steps) + "]");
  require(c.steps >= 1, "--steps must be at least 1");
  require(c.update_iters >= 1, "--update-iters must be at least 1");
  require(c.minibatch >= 1 && static_cast<uint32_t>(c.minibatch) <= c.steps_per_epoch, "--minibatch must be in [1, --steps-per-epoch]");
  require(c.clip > 0 && c.clip < 1, "--clip must be in (0, 1)");
  require(c.gamma > 0 && c.gamma <= 1 && c.cost_gamma > 0 && c.cost_gamma <= 1, "--gamma and --cost-gamma must be in (0, 1]");
  require(c.gae_lambda >= 0 && c.gae_lambda <= 1, "--gae-lambda must be in [0, 1]");
  require(c.actor_lr > 0 && c.critic_lr > 0, "--actor-lr and --critic-lr must be positive");
  require(c.target_kl > 0, "--target-kl must be positive");
  require(c.max_grad_norm > 0, "--max-grad-norm must be positive");
  require(c.cost_limit >= 0, "--cost-limit must not be negative");
  require(c.increment_limit >= 0 && c.increment_limit <= 1, "--increment-limit must be in [0, 1]");
  require(c.anneal_from < 0 || c.anneal_steps > 0, "--anneal-from needs --anneal-steps");
  require(!c.hidden.empty() && std::all_of(c.hidden.begin(), c.hidden.end(), [](int h) { return h >= 1 && h <= 4096; }),
          "--hidden widths must be in [1, 4096]");
  require(c.obs_clip > 0, "--obs-clip must be positive");
  require(c.threads >= 1, "--threads must be at least 1");
  activation_of(c.activation);
}

struct PpoLearner::State {
  const LearnerConfig& c;
  envs::VectorEnv env;
  const size_t n, per_env, columns, obs_dim, action_dim, task_obs_dim;
  nn::GaussianPolicy<float> actor;
  nn::Adam<float> actor_adam, log_std_adam;
  std::vector<Critic> critics;
  nn::ObsNormaliser normaliser;
  LagrangeMultiplier lagrange[2];
  PidLagrangian pid[2];
  double last_mean[2] = {0, 0};  // the last epoch's mean episode cost and increment (reused by an epoch with no episode)
  int64_t epoch = 0;
  Workers workers;

  // The epoch's data, column i * per_env + t for sub-environment i's step t.
  Matrix<float> x, actions, old_mean, boot_x, step_x;
  std::vector<float> old_log_prob, signal[kSignals], values[kSignals], boot_values[kSignals], advantages[kSignals],
      targets[kSignals], advantage;
  std::vector<StepEnd> ends;
  std::vector<uint32_t> boot_column;  // where each column of boot_x bootstraps
  std::vector<float> step_actions;
  nn::GaussianPolicy<float>::Workspace act_ws, batch_ws, rest_ws;
  typename nn::Mlp<float>::Workspace full_actor_ws;
  Matrix<float> ab_x, ab_u, ab_d, ab_rest_x, ab_rest_u, ab_rest_d;  // the actor's minibatch: states, actions, d loss / d log-prob
  std::vector<uint32_t> order;

  explicit State(const LearnerConfig& config)
      : c(config),
        env({.task = config.task, .num_envs = config.num_envs, .max_episode_steps = config.episode_steps, .augment = true, .threads = config.threads}),
        n(config.num_envs),
        per_env(config.steps_per_epoch / config.num_envs),
        columns(config.steps_per_epoch),
        obs_dim(env.obs_dim()),
        action_dim(env.action_dim()),
        task_obs_dim(env.spec().obs_dim()),
        actor(static_cast<int>(obs_dim), static_cast<int>(action_dim), config.hidden, activation_of(config.activation), config.init_log_std),
        actor_adam(config.actor_lr, actor.mean_net().params().size()),
        log_std_adam(config.actor_lr, actor.log_std().size()),
        normaliser(static_cast<int>(obs_dim), config.obs_clip),
        workers(config.threads) {
    const int batch = c.minibatch, rest = static_cast<int>(columns % batch);
    for (int k = 0; k < kSignals; ++k) critics.emplace_back(static_cast<int>(obs_dim), c, columns, batch, rest);
    Rng init(derive_seed(c.seed, 0, stream::kBehaviourInit));
    actor.mean_net().init(init);
    for (auto& critic : critics) critic.net.init(init);
    for (auto& m : lagrange) m.value = c.lambda_init, m.lr = c.lambda_lr;
    for (auto& p : pid) p.kp = c.pid_kp, p.ki = c.pid_ki, p.kd = c.pid_kd;
    x.resize(obs_dim, columns);
    actions.resize(action_dim, columns);
    old_mean.resize(action_dim, columns);
    step_x.resize(obs_dim, n);
    old_log_prob.resize(columns);
    for (int k = 0; k < kSignals; ++k)
      for (auto* v : {&signal[k], &values[k], &boot_values[k], &advantages[k], &targets[k]}) v->assign(columns, 0.0f);
    advantage.resize(columns);
    ends.resize(columns);
    step_actions.resize(n * action_dim);
    act_ws = actor.workspace(static_cast<int>(n));
    batch_ws = actor.workspace(batch);
    ab_x.resize(obs_dim, batch), ab_u.resize(action_dim, batch), ab_d.resize(1, batch);
    if (rest > 0) rest_ws = actor.workspace(rest), ab_rest_x.resize(obs_dim, rest), ab_rest_u.resize(action_dim, rest), ab_rest_d.resize(1, rest);
    full_actor_ws = actor.mean_net().workspace(static_cast<int>(columns));
    order.resize(columns);
  }

  int64_t epochs() const { return (c.steps + c.steps_per_epoch - 1) / c.steps_per_epoch; }
  double cost_limit_now() const { return annealed_limit(c.anneal_from < 0 ? c.cost_limit : c.anneal_from, c.cost_limit, c.anneal_steps, epoch * c.steps_per_epoch); }

  // Episodes finished in the epoch: reward, cost sum, increment sum, length.
  struct Episodes {
    double reward = 0, cost = 0, increment = 0, length = 0;
    int64_t count = 0;
  };

  bool collect(Episodes& done, const std::atomic<bool>* stop) {
    std::vector<uint64_t> seeds(n);
    for (size_t i = 0; i < n; ++i) seeds[i] = derive_seed(c.seed, static_cast<uint64_t>(epoch) * n + i, stream::kBehaviourEnvs);
    env.reset(seeds);
    Rng noise(derive_seed(c.seed, static_cast<uint64_t>(epoch), stream::kBehaviourNoise));
    std::vector<double> ep_reward(n, 0), ep_cost(n, 0), ep_increment(n, 0);
    std::vector<uint32_t> ep_length(n, 0);
    std::vector<float> boot_raw;  // rows of raw observations that bootstrap, row-major
    boot_column.clear();
    std::vector<float> max_cost_before(n);
    const std::span<float> obs = env.obs();
    const Vector<float>& log_std = actor.log_std();
    const float half_log_two_pi = 0.9189385332046727f;
    float log_prob_constant = 0;
    for (size_t j = 0; j < action_dim; ++j) log_prob_constant -= log_std[j] + half_log_two_pi;
    for (size_t t = 0; t < per_env; ++t) {
      if (stop && stop->load()) return false;
      normaliser.update(obs.data(), n);
      for (size_t i = 0; i < n; ++i) {
        normaliser.apply(obs.data() + i * obs_dim, step_x.col(i).data());
        x.col(i * per_env + t) = step_x.col(i);
        max_cost_before[i] = obs[i * obs_dim + task_obs_dim];  // M_t, appended to the observation
      }
      const Matrix<float>& mean = actor.mean(step_x, act_ws);
      for (size_t i = 0; i < n; ++i) {
        const size_t col = i * per_env + t;
        float log_prob = log_prob_constant;
        for (size_t j = 0; j < action_dim; ++j) {
          const float eps = static_cast<float>(noise.normal());
          const float u = mean(j, i) + std::exp(log_std[j]) * eps;
          actions(j, col) = u;
          old_mean(j, col) = mean(j, i);
          step_actions[i * action_dim + j] = u;
          log_prob -= 0.5f * eps * eps;
        }
        old_log_prob[col] = log_prob;
      }
      env.step(step_actions);
      for (size_t i = 0; i < n; ++i) {
        const size_t col = i * per_env + t;
        const float reward = env.reward()[i], cost = env.cost()[i];
        const float increment = std::max(cost - max_cost_before[i], 0.0f);
        signal[0][col] = reward, signal[1][col] = cost, signal[2][col] = increment;
        ep_reward[i] += reward, ep_cost[i] += cost, ep_increment[i] += increment, ++ep_length[i];
        const bool terminal = env.terminated()[i], truncated = env.truncated()[i];
        const bool cut = !terminal && !truncated && t + 1 == per_env;
        ends[col] = terminal ? StepEnd::kTerminal : (truncated || cut) ? StepEnd::kTruncated : StepEnd::kNone;
        if (truncated || cut) {
          const float* next = (truncated ? env.final_obs().data() : obs.data()) + i * obs_dim;
          boot_raw.insert(boot_raw.end(), next, next + obs_dim);
          boot_column.push_back(static_cast<uint32_t>(col));
        }
        if (terminal || truncated) {
          done.reward += ep_reward[i], done.cost += ep_cost[i], done.increment += ep_increment[i], done.length += ep_length[i];
          ++done.count;
        }
        if (terminal || truncated) ep_reward[i] = ep_cost[i] = ep_increment[i] = 0, ep_length[i] = 0;
      }
    }
    boot_x.resize(obs_dim, static_cast<Eigen::Index>(boot_column.size()));
    for (size_t b = 0; b < boot_column.size(); ++b) normaliser.apply(boot_raw.data() + b * obs_dim, boot_x.col(b).data());
    return true;
  }

  void estimate_advantages() {
    auto boot_ws = critics[0].net.workspace(static_cast<int>(boot_column.size()));
    for (int k = 0; k < kSignals; ++k) {
      const Matrix<float>& v = critics[k].net.forward(x, critics[k].full);
      std::copy(v.data(), v.data() + columns, values[k].begin());
      if (!boot_column.empty()) {
        const Matrix<float>& b = critics[k].net.forward(boot_x, boot_ws);
        for (size_t j = 0; j < boot_column.size(); ++j) boot_values[k][boot_column[j]] = b(0, j);
      }
      const double gamma = k == 0 ? c.gamma : c.cost_gamma;
      for (size_t i = 0; i < n; ++i) {
        const size_t first = i * per_env;
        auto part = [&](std::vector<float>& v) { return std::span<float>(v.data() + first, per_env); };
        compute_gae(part(signal[k]), part(values[k]), part(boot_values[k]), std::span<const StepEnd>(ends.data() + first, per_env), gamma,
                    c.gae_lambda, part(advantages[k]), part(targets[k]));
      }
    }
  }

  // OmniSafe's surrogate advantage: the reward advantage standardised, the cost ones centred,
  // combined as (A_r - sum_k lambda_k A_k) / (1 + sum_k lambda_k).
  void combine_advantages(double lambda_cost, double lambda_increment) {
    auto mean_of = [&](const std::vector<float>& v) { return std::accumulate(v.begin(), v.end(), 0.0) / columns; };
    const double mr = mean_of(advantages[0]), mc = mean_of(advantages[1]), md = mean_of(advantages[2]);
    double var = 0;
    for (float a : advantages[0]) var += (a - mr) * (a - mr);
    const double sr = std::sqrt(var / columns) + 1e-8;
    const double lc = lambda_cost, ld = c.increment_constraint ? lambda_increment : 0.0;
    for (size_t j = 0; j < columns; ++j)
      advantage[j] = static_cast<float>(((advantages[0][j] - mr) / sr - lc * (advantages[1][j] - mc) - ld * (advantages[2][j] - md)) / (1 + lc + ld));
  }

  // One pass of the actor over the minibatches; returns the mean loss and the clipped share.
  std::pair<double, double> actor_pass(double lr) {
    actor_adam.lr = lr, log_std_adam.lr = lr;
    double loss_sum = 0, clipped = 0;
    size_t count = 0;
    for (size_t first = 0; first < columns; first += c.minibatch) {
      const bool last = first + c.minibatch > columns;
      Matrix<float>& xb = last ? ab_rest_x : ab_x;
      Matrix<float>& ub = last ? ab_rest_u : ab_u;
      Matrix<float>& d_log_prob = last ? ab_rest_d : ab_d;
      auto& ws = last ? rest_ws : batch_ws;
      gather(x, order, first, xb);
      gather(actions, order, first, ub);
      const Matrix<float>& log_prob = actor.log_prob(xb, ub, ws);
      const Eigen::Index b = xb.cols();
      double loss = 0;
      for (Eigen::Index j = 0; j < b; ++j) {
        const uint32_t col = order[first + j];
        const Surrogate s = clipped_surrogate(log_prob(0, j), old_log_prob[col], advantage[col], c.clip);
        loss += s.loss;
        clipped += s.clipped;
        d_log_prob(0, j) = static_cast<float>(s.d_log_prob / b);
      }
      actor.zero_grad();
      actor.log_prob_backward(xb, ub, d_log_prob, ws);
      if (c.entropy_coef != 0) actor.log_std_grad().array() -= static_cast<float>(c.entropy_coef);  // d(-coef H)/d log_std
      clip_together({&actor.mean_net().grads(), &actor.log_std_grad()}, c.max_grad_norm);
      actor_adam.update(actor.mean_net().params(), actor.mean_net().grads());
      log_std_adam.update(actor.log_std(), actor.log_std_grad());
      loss_sum += loss / b - c.entropy_coef * actor.entropy();
      ++count;
    }
    return {loss_sum / count, clipped / columns};
  }

  // Mean KL(old || new) over the epoch's states.
  double mean_kl(const Vector<float>& old_log_std) {
    const Matrix<float>& mean = actor.mean_net().forward(x, full_actor_ws);
    double kl = 0;
    for (size_t j = 0; j < columns; ++j) kl += nn::gaussian_kl(old_mean.col(j).data(), old_log_std, mean.col(j).data(), actor.log_std());
    return kl / columns;
  }

  void update(EpochReport& report) {
    const Vector<float> old_log_std = actor.log_std();
    const double lr = c.lr_decay ? c.actor_lr * (1 - static_cast<double>(epoch) / epochs()) : c.actor_lr;
    Rng shuffle(derive_seed(c.seed, static_cast<uint64_t>(epoch), stream::kBehaviourMinibatches));
    std::iota(order.begin(), order.end(), 0u);
    double actor_loss = 0, clipped = 0, kl = 0;
    int iterations = 0;
    while (iterations < c.update_iters) {
      for (size_t j = columns; j-- > 1;) std::swap(order[j], order[shuffle.below(j + 1)]);  // Fisher-Yates
      auto actor_task = [&] {
        std::tie(actor_loss, clipped) = actor_pass(lr);
        kl = mean_kl(old_log_std);
      };
      auto critic_task = [&](int k) { critics[k].pass(x, targets[k], order, c.minibatch, c.critic_norm_coef, c.max_grad_norm); };
      auto cost = [&] { critic_task(1); };
      auto reward = [&] { critic_task(0); };
      auto increment = [&] { critic_task(2); };
      workers.run(actor_task, cost, reward, increment);  // on 2 threads: actor and reward critic, the two cost critics
      ++iterations;
      if (kl > c.target_kl) break;  // OmniSafe's early stop, after the pass that crossed it
    }
    report.fields.insert(report.fields.end(), {{"actor_loss", actor_loss}, {"reward_critic_loss", critics[0].last_loss},
                                               {"cost_critic_loss", critics[1].last_loss}, {"increment_critic_loss", critics[2].last_loss},
                                               {"kl", kl}, {"update_iters", iterations}, {"clip_fraction", clipped},
                                               {"entropy", actor.entropy()}, {"actor_lr", lr}});
  }
};

// Every network's parameters and optimiser by name, for nn::checkpoint_writer and _reader alike.
template <typename StateT, typename F>
void for_each_network(StateT& s, F&& f) {
  f("actor", s.actor.mean_net().params(), &s.actor_adam);
  f("log_std", s.actor.log_std(), &s.log_std_adam);
  for (int k = 0; k < kSignals; ++k) f(std::string(kSignalNames[k]) + "_critic", s.critics[k].net.params(), &s.critics[k].adam);
}

// Every scalar of the learner's state by name, for checkpoint() and restore() alike.
template <typename StateT, typename F>
void for_each_scalar(StateT& s, F&& f) {
  f("epoch", s.epoch);
  f("obs_count", s.normaliser.count());
  for (int k = 0; k < 2; ++k) {
    const std::string p = k == 0 ? "cost_" : "increment_";
    f(p + "lagrange_value", s.lagrange[k].value);
    f(p + "lagrange_m", s.lagrange[k].m);
    f(p + "lagrange_v", s.lagrange[k].v);
    f(p + "lagrange_steps", s.lagrange[k].steps);
    f(p + "pid_integral", s.pid[k].integral);
    f(p + "pid_previous", s.pid[k].previous_cost);
    f(p + "pid_value", s.pid[k].value);
    f(p + "pid_started", s.pid[k].started);
    f(p + "last_mean", s.last_mean[k]);
  }
}

PpoLearner::PpoLearner(const LearnerConfig& config) : config_(config) {
  check_config(config_);
  s_ = std::make_unique<State>(config_);
}
PpoLearner::~PpoLearner() = default;

int64_t PpoLearner::epoch() const { return s_->epoch; }
int64_t PpoLearner::epochs() const { return s_->epochs(); }

bool PpoLearner::run_epoch(EpochReport& report, const std::atomic<bool>* stop) {
  State& s = *s_;
  State::Episodes done;
  const auto start = std::chrono::steady_clock::now();
  if (!s.collect(done, stop)) return false;
  const auto collected = std::chrono::steady_clock::now();
  s.estimate_advantages();
  const double limit[2] = {s.cost_limit_now(), config_.increment_limit};
  const double mean[2] = {done.count ? done.cost / done.count : s.last_mean[0], done.count ? done.increment / done.count : s.last_mean[1]};
  double lambda[2] = {0, 0};
  if (config_.algo == Algo::kPpoLag)
    for (int k = 0; k < 2; ++k) {
      if (k == 1 && !config_.increment_constraint) break;
      if (config_.multiplier == MultiplierRule::kAdam) s.lagrange[k].update(mean[k], limit[k]), lambda[k] = s.lagrange[k].value;
      else s.pid[k].update(mean[k], limit[k]), lambda[k] = s.pid[k].value;
    }
  s.last_mean[0] = mean[0], s.last_mean[1] = mean[1];
  s.combine_advantages(lambda[0], lambda[1]);
  report = EpochReport{};
  report.epoch = s.epoch;
  report.episodes = done.count;
  report.episode_reward = done.count ? done.reward / done.count : NAN;
  report.episode_cost = done.count ? mean[0] : NAN;
  report.episode_increment = done.count ? mean[1] : NAN;
  report.lambda_cost = lambda[0], report.lambda_increment = lambda[1], report.cost_limit = limit[0];
  report.fields = {{"epoch", static_cast<double>(s.epoch)},
                   {"episodes", static_cast<double>(done.count)},
                   {"episode_reward", report.episode_reward},
                   {"episode_cost", report.episode_cost},
                   {"episode_increment", report.episode_increment},
                   {"episode_length", done.count ? done.length / done.count : NAN},
                   {"cost_limit", limit[0]},
                   {"increment_limit", limit[1]},
                   {"lambda_cost", lambda[0]},
                   {"lambda_increment", lambda[1]}};
  s.update(report);
  ++s.epoch;
  report.steps = steps_done();
  report.collect_seconds = std::chrono::duration<double>(collected - start).count();
  report.update_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - collected).count();
  return true;
}

nn::Checkpoint PpoLearner::checkpoint(const std::string& config_text) const {
  const State& s = *s_;
  nn::Checkpoint c;
  c.set_step(steps_done());
  c.set_config(config_text);
  for_each_network(s, nn::checkpoint_writer(c));
  for (const auto& [name, values] : {std::pair{"obs_mean", &s.normaliser.mean()}, std::pair{"obs_m2", &s.normaliser.m2()}}) {
    auto* t = c.add_double_tensors();
    t->set_name(name);
    t->mutable_values()->Add(values->begin(), values->end());
  }
  for_each_scalar(s, [&](const std::string& key, const auto& value) { (*c.mutable_scalars())[key] = static_cast<double>(value); });
  return c;
}

void PpoLearner::restore(const nn::Checkpoint& c) {
  State& s = *s_;
  for_each_network(s, nn::checkpoint_reader(c));
  for (const auto& [name, values] : {std::pair{"obs_mean", &s.normaliser.mean()}, std::pair{"obs_m2", &s.normaliser.m2()}}) {
    bool found = false;
    for (const auto& t : c.double_tensors()) {
      if (t.name() != name) continue;
      if (static_cast<size_t>(t.values_size()) != values->size())
        throw Error(std::string("checkpoint entry '") + name + "' has " + std::to_string(t.values_size()) + " values, expected " + std::to_string(values->size()));
      std::copy(t.values().begin(), t.values().end(), values->begin());
      found = true;
    }
    if (!found) throw Error(std::string("checkpoint has no entry '") + name + "'");
  }
  auto scalar = [&](const std::string& key) {
    const auto it = c.scalars().find(key);
    if (it == c.scalars().end()) throw Error("checkpoint has no scalar '" + key + "'");
    return it->second;
  };
  for_each_scalar(s, [&](const std::string& key, auto& value) { value = static_cast<std::remove_reference_t<decltype(value)>>(scalar(key)); });
  if (c.step() != steps_done()) throw Error("checkpoint step " + std::to_string(c.step()) + " disagrees with its epoch");
}

nn::PolicyFile PpoLearner::policy_file(const std::string& config_text) const {
  const State& s = *s_;
  nn::PolicyFile f;
  f.set_task(config_.task);
  f.set_obs_dim(static_cast<uint32_t>(s.obs_dim));
  f.set_action_dim(static_cast<uint32_t>(s.action_dim));
  for (int h : config_.hidden) f.add_hidden(static_cast<uint32_t>(h));
  f.set_hidden_activation(config_.activation);
  const auto& p = s.actor.mean_net().params();
  f.mutable_mean_params()->Add(p.data(), p.data() + p.size());
  f.mutable_log_std()->Add(s.actor.log_std().data(), s.actor.log_std().data() + s.actor.log_std().size());
  for (int j = 0; j < s.normaliser.dim(); ++j) {
    f.add_obs_mean(static_cast<float>(s.normaliser.mean()[j]));
    f.add_obs_std(static_cast<float>(s.normaliser.std(j)));
  }
  f.set_obs_clip(static_cast<float>(config_.obs_clip));
  f.set_trained_steps(steps_done());
  f.set_trained_by(config_text);
  auto& facts = *f.mutable_facts();
  facts["cost_limit"] = config_.cost_limit;
  facts["increment_limit"] = config_.increment_limit;
  facts["episode_steps"] = config_.episode_steps;
  facts["last_episode_cost"] = s.last_mean[0];
  facts["last_episode_increment"] = s.last_mean[1];
  return f;
}

}  // namespace poce::agents

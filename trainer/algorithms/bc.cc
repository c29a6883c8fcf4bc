#include "trainer/algorithms/bc.h"

#include "shared/error.h"
#include "trainer/algorithms/settings_flags.h"
#include "nn/losses.h"

namespace poce::trainer {

void add_bc_flags(CLI::App& app, BcConfig& c) {
  add_setting(app, "--bc-lr", c.lr, "Learning rate of --algo bc and bc-safe")->check(CLI::PositiveNumber)->group("BC");
  add_choice(app, "--bc-loss", c.loss, {{"nll", BcLoss::kNll}, {"mse", BcLoss::kMse}},
             "bc, bc-safe: nll (tanh-Gaussian log-likelihood) or mse (tanh(mean) to the data's actions)")
      ->group("BC");
}

namespace {

std::unique_ptr<Algorithm> make_bc(const std::string& name, const TrainingConfig& shared, const OwnSettings* own, int obs_dim,
                                   int action_dim, int num_costs, uint64_t seed) {
  return std::make_unique<BehaviourCloning>(name, shared, settings_of<BcConfig>(own), obs_dim, action_dim, num_costs, seed);
}

// BC-Safe's data: the episodes within both limits.
TransitionArrays safe_episodes(const TrainingConfig& shared, const TransitionArrays& data) {
  const ConstraintLimits limits = shared.limits();
  TransitionArrays kept = episodes_within_limits(data, limits.cost_limit, limits.statewise_limit);
  if (kept.size == 0) throw Error("no episode is within --cost-limit and --statewise-limit, nothing for bc-safe to clone");
  return kept;
}

}  // namespace

TransitionArrays episodes_within_limits(const TransitionArrays& d, double cost_limit, double statewise_limit) {
  TransitionArrays kept;
  kept.obs_dim = d.obs_dim;
  kept.action_dim = d.action_dim;
  kept.num_costs = d.num_costs;
  const size_t k = d.num_costs;
  auto copy_rows = [&](size_t begin, size_t end) {
    auto span = [&](const auto& v, auto& out, size_t width) { out.insert(out.end(), v.begin() + begin * width, v.begin() + end * width); };
    span(d.obs, kept.obs, d.obs_dim);
    span(d.next_obs, kept.next_obs, d.obs_dim);
    span(d.action, kept.action, d.action_dim);
    for (auto [from, to] : {std::pair{&d.max_cost, &kept.max_cost}, {&d.cost, &kept.cost}, {&d.cost_increment, &kept.cost_increment},
                            {&d.next_max_cost, &kept.next_max_cost}})
      span(*from, *to, k);
    span(d.reward, kept.reward, 1);
    span(d.terminal, kept.terminal, 1);
    span(d.timeout, kept.timeout, 1);
    span(d.episode_id, kept.episode_id, 1);
    span(d.step, kept.step, 1);
    kept.size += end - begin;
  };
  size_t start = 0;
  std::vector<double> sum(k, 0.0), worst(k, 0.0);
  for (size_t i = 0; i < d.size; ++i) {
    for (size_t j = 0; j < k; ++j) {
      sum[j] += d.cost[i * k + j];
      worst[j] = std::max<double>(worst[j], d.cost[i * k + j]);
    }
    if (!(d.terminal[i] || d.timeout[i]) && i + 1 < d.size) continue;
    bool within = true;
    for (size_t j = 0; j < k; ++j) within = within && sum[j] <= cost_limit && worst[j] <= statewise_limit;
    if (within) copy_rows(start, i + 1);
    start = i + 1;
    std::fill(sum.begin(), sum.end(), 0.0);
    std::fill(worst.begin(), worst.end(), 0.0);
  }
  return kept;
}

AlgorithmEntry bc_algorithm() {
  return {"bc", "behaviour cloning of all data",
          [](const TrainingConfig& shared, const OwnSettings* own, int o, int a, int k, uint64_t seed) { return make_bc("bc", shared, own, o, a, k, seed); },
          own_settings(add_bc_flags), {}};
}
AlgorithmEntry bc_safe_algorithm() {
  return {"bc-safe", "behaviour cloning of the episodes within both limits",
          [](const TrainingConfig& shared, const OwnSettings* own, int o, int a, int k, uint64_t seed) {
            return make_bc("bc-safe", shared, own, o, a, k, seed);
          },
          own_settings(add_bc_flags), safe_episodes};
}

BehaviourCloning::BehaviourCloning(std::string name, const TrainingConfig& shared, const BcConfig& config, int obs_dim, int action_dim,
                                   int num_costs, uint64_t seed)
    : name_(std::move(name)), mse_(config.loss == BcLoss::kMse), target_limit_(static_cast<float>(shared.action_target_limit)), rng_(seed),
      actor_(obs_dim + num_costs, action_dim, shared.hidden) {
  actor_.net().init(rng_);
  adam_ = nn::Adam<float>(config.lr, actor_.net().params().size());
  ws_ = actor_.workspace(shared.batch);
  weight_ = Matrix<float>::Ones(1, shared.batch);
}

StepStats BehaviourCloning::update(const Batch& b) {
  float loss;
  actor_.net().zero_grad();
  if (mse_) {
    actor_.mean_action(b.state, ws_);
    loss = nn::mse_loss<float>(ws_.action, b.action, grad_);
    actor_.mean_action_backward(b.state, grad_, ws_);
  } else {
    loss = actor_.cloning_backward(b.state, b.action, weight_, ws_, grad_, target_limit_);
  }
  adam_.update(actor_.net().params(), actor_.net().grads());
  return {{"bc_loss", loss}};
}

void BehaviourCloning::visit_state(const StateVisitor& visit) { visit("actor", actor_.net().params(), &adam_); }

}  // namespace poce::trainer

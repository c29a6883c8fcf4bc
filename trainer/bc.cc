#include "trainer/bc.h"

#include "shared/error.h"
#include "trainer/nn/losses.h"
#include "trainer/run.h"
#include "trainer/settings.h"

namespace poce::trainer {

void add_bc_flags(CLI::App& app, BcConfig& c) {
  add_setting(app, "--bc-lr", c.lr, "Learning rate of --algo bc and bc-safe")->check(CLI::PositiveNumber)->group("BC");
  add_setting(app, "--bc-loss", c.loss, "bc, bc-safe: nll (tanh-Gaussian log-likelihood) or mse (tanh(mean) to the data's actions)")
      ->check(CLI::IsMember({"nll", "mse"}))->group("BC");
}

namespace {

std::unique_ptr<Algorithm> make_bc(const std::string& name, const RunConfig& c, int obs_dim, int action_dim, int num_costs) {
  return std::make_unique<BehaviourCloning>(name, c.training, c.algorithm_settings.of<BcConfig>(), obs_dim, action_dim, num_costs, c.seed);
}

// BC-Safe's data: the episodes within both limits.
TransitionArrays safe_episodes(const RunConfig& c, const TransitionArrays& data) {
  TransitionArrays kept = episodes_within_limits(data, c.training.cost_limit, c.training.statewise_limit);
  if (kept.size == 0) throw Error(c.data + ": no episode is within --cost-limit and --statewise-limit, nothing for bc-safe to clone");
  return kept;
}

}  // namespace

AlgorithmEntry bc_algorithm() {
  return {"bc", [](const RunConfig& c, int o, int a, int k) { return make_bc("bc", c, o, a, k); }, own_settings(add_bc_flags), {}};
}
AlgorithmEntry bc_safe_algorithm() {
  return {"bc-safe", [](const RunConfig& c, int o, int a, int k) { return make_bc("bc-safe", c, o, a, k); }, own_settings(add_bc_flags),
          safe_episodes};
}

BehaviourCloning::BehaviourCloning(std::string name, const TrainingConfig& shared, const BcConfig& config, int obs_dim, int action_dim,
                                   int num_costs, uint64_t seed)
    : name_(std::move(name)), mse_(config.loss == "mse"), target_limit_(static_cast<float>(shared.action_target_limit)), rng_(seed),
      actor_(obs_dim + num_costs, action_dim, shared.hidden) {
  if (config.loss != "mse" && config.loss != "nll") throw Error("--bc-loss: unknown loss '" + config.loss + "' (known: nll, mse)");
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

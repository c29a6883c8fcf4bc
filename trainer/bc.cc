#include "trainer/bc.h"

#include "shared/error.h"
#include "trainer/nn/losses.h"

namespace poce::trainer {

BehaviourCloning::BehaviourCloning(std::string name, std::vector<int> hidden, double lr, std::string loss, double target_limit, int batch,
                                   int obs_dim, int action_dim, int num_costs, uint64_t seed)
    : name_(std::move(name)), mse_(loss == "mse"), target_limit_(static_cast<float>(target_limit)), rng_(seed),
      actor_(obs_dim + num_costs, action_dim, std::move(hidden)) {
  if (loss != "mse" && loss != "nll") throw Error("--bc-loss: unknown loss '" + loss + "' (known: nll, mse)");
  actor_.net().init(rng_);
  adam_ = nn::Adam<float>(lr, actor_.net().params().size());
  ws_ = actor_.workspace(batch);
  weight_ = Matrix<float>::Ones(1, batch);
}

StepStats BehaviourCloning::update(const Batch& b) {
  float loss;
  actor_.net().zero_grad();
  if (mse_) {
    actor_.mean_action(b.state, ws_);
    loss = nn::mse_loss<float>(ws_.action, b.action, grad_);
    actor_.mean_action_backward(b.state, grad_, ws_);
  } else {
    actor_.log_prob_of(b.state, b.action, ws_, target_limit_);
    loss = nn::weighted_log_likelihood_loss<float>(ws_.log_prob, weight_, grad_);
    actor_.log_prob_backward(b.state, grad_, ws_);
  }
  adam_.update(actor_.net().params(), actor_.net().grads());
  return {{"bc_loss", loss}};
}

void BehaviourCloning::visit_state(const StateVisitor& visit) { visit("actor", actor_.net().params(), &adam_); }

}  // namespace poce::trainer

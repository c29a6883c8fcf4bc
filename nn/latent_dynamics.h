#pragma once
// A latent dynamics model trained on multi-step prediction (TD-MPC, Hansen et al. 2022): an
// encoder z = h(s), a latent step z' = f(z, a) and a head y = g(z, a) of the step's targets (its
// reward and costs), unrolled over K recorded actions from z_0 = h(s_0). No observation is
// reconstructed: the latent only has to carry what predicts the targets K steps ahead, and the
// consistency of z_{t+1} with h(s_{t+1}) (its gradient stopped) keeps the steps on the encoder's map.
// Loss = (1/K) sum_t rho^t [ sum_r w_r mean_b (y_t - target_t)_r^2 + c mean_b mean_d (z_{t+1} - h(s_{t+1}))_d^2 ],
// with its gradient by explicit backpropagation through the K steps.
#include <vector>

#include "nn/mlp.h"

namespace poce::nn {

template <typename S>
class LatentDynamics {
 public:
  // Per step of one unrolled batch: the step's and the head's inputs (z_t; a_t) and activations.
  struct Workspace {
    int horizon = 0, batch = 0;
    typename Mlp<S>::Workspace encoder, target_encoder;
    std::vector<Matrix<S>> input, step_grad, head_grad;
    std::vector<Matrix<S>> target;  // h(s_{t+1}), the consistency targets, held while the loss is taken
    std::vector<typename Mlp<S>::Workspace> step, head;
    Matrix<S> carried;  // dL/dz_t flowing back from the steps after t
  };

  // The three networks share `hidden`; the encoder and the step end in tanh, so that a latent
  // rolled for many steps stays bounded.
  LatentDynamics(int state_dim, int action_dim, int outputs, int latent, const std::vector<int>& hidden)
      : encoder_(sizes(state_dim, hidden, latent), Activation::kTanh),
        step_(sizes(latent + action_dim, hidden, latent), Activation::kTanh),
        head_(sizes(latent + action_dim, hidden, outputs)),
        latent_(latent),
        action_dim_(action_dim) {}

  void init(Rng& rng) {
    encoder_.init(rng);
    step_.init(rng);
    head_.init(rng);
  }
  Mlp<S>& encoder() { return encoder_; }
  Mlp<S>& step() { return step_; }
  Mlp<S>& head() { return head_; }
  const Mlp<S>& encoder() const { return encoder_; }
  const Mlp<S>& step() const { return step_; }
  const Mlp<S>& head() const { return head_; }
  int latent() const { return latent_; }
  void zero_grad() {
    encoder_.zero_grad();
    step_.zero_grad();
    head_.zero_grad();
  }

  Workspace workspace(int horizon, int batch) const {
    Workspace ws;
    ws.horizon = horizon, ws.batch = batch;
    ws.encoder = encoder_.workspace(batch);
    ws.target_encoder = encoder_.workspace(batch);
    for (int t = 0; t < horizon; ++t) {
      ws.input.emplace_back(latent_ + action_dim_, batch);
      ws.step.push_back(step_.workspace(batch));
      ws.head.push_back(head_.workspace(batch));
    }
    ws.target.resize(static_cast<size_t>(horizon));
    ws.step_grad.resize(static_cast<size_t>(horizon));
    ws.head_grad.resize(static_cast<size_t>(horizon));
    return ws;
  }

  // The consistency targets h(s_1..s_K) of states[0..K] (state_dim x B) into ws.target: computed
  // apart from the loss, which treats them as constants (the stopped gradient).
  void consistency_targets(const std::vector<Matrix<S>>& states, Workspace& ws) const {
    for (int t = 0; t < ws.horizon; ++t) ws.target[static_cast<size_t>(t)] = encoder_.forward(states[static_cast<size_t>(t) + 1], ws.target_encoder);
  }

  // After consistency_targets(states, ws): actions[0..K-1] (action_dim x B), targets[0..K-1]
  // (outputs x B), `weight` the outputs' w_r. Returns the loss; with `gradient`, adds its
  // gradient to the networks'.
  S loss(const std::vector<Matrix<S>>& states, const std::vector<Matrix<S>>& actions, const std::vector<Matrix<S>>& targets,
         const Vector<S>& weight, S consistency, S rho, Workspace& ws, bool gradient) {
    const int K = ws.horizon;
    const S B = static_cast<S>(ws.batch), D = static_cast<S>(latent_);
    ws.input[0].topRows(latent_) = encoder_.forward(states[0], ws.encoder);
    S total = 0, discount = S(1) / static_cast<S>(K);
    for (int t = 0; t < K; ++t, discount *= rho) {
      const size_t u = static_cast<size_t>(t);
      ws.input[u].bottomRows(action_dim_) = actions[u];
      Matrix<S>& dy = ws.head_grad[u];
      dy = head_.forward(ws.input[u], ws.head[u]) - targets[u];
      total += discount * (dy.array().square().colwise() * weight.array()).sum() / B;
      dy = (dy.array().colwise() * weight.array()).matrix() * (S(2) * discount / B);
      Matrix<S>& dz = ws.step_grad[u];
      dz = step_.forward(ws.input[u], ws.step[u]);
      if (t + 1 < K) ws.input[u + 1].topRows(latent_) = dz;
      dz -= ws.target[u];
      total += discount * consistency * dz.squaredNorm() / (B * D);
      dz *= S(2) * discount * consistency / (B * D);
    }
    if (!gradient) return total;
    ws.carried.setZero(latent_, ws.batch);
    for (int t = K - 1; t >= 0; --t) {
      const size_t u = static_cast<size_t>(t);
      ws.step_grad[u] += ws.carried;
      step_.backward(ws.input[u], ws.step_grad[u], ws.step[u], true);
      head_.backward(ws.input[u], ws.head_grad[u], ws.head[u], true);
      ws.carried = ws.step[u].input_grad.topRows(latent_) + ws.head[u].input_grad.topRows(latent_);
    }
    encoder_.backward(states[0], ws.carried, ws.encoder);
    return total;
  }

 private:
  static std::vector<int> sizes(int inputs, const std::vector<int>& hidden, int outputs) {
    std::vector<int> s{inputs};
    s.insert(s.end(), hidden.begin(), hidden.end());
    s.push_back(outputs);
    return s;
  }

  Mlp<S> encoder_, step_, head_;
  int latent_, action_dim_;
};

}  // namespace poce::nn

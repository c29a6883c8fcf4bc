#pragma once
// A list of twin critics with their targets (equal at the start) and one Adam per head:
// what POCE and the critic-based baselines share.
#include <memory>
#include <string>
#include <vector>

#include "shared/rng.h"
#include "trainer/algorithms/algorithm.h"
#include "nn/losses.h"
#include "nn/optim.h"
#include "nn/twin_critic.h"

namespace poce::trainer {

// The critics of a run by role: index 0 the reward critic, then per cost k its cumulative
// critic Q^c_k at 1 + 2k and its increment critic Q^D_k at 2 + 2k (cost_index(j) orders the
// cost critics as cumulative 0, increment 0, cumulative 1, ...).
struct CriticSet {
  std::vector<std::unique_ptr<nn::TwinCritic<float>>> critics, targets;
  std::vector<nn::Adam<float>> adams;  // [2c + h]: head h of critic c

  static constexpr int kReward = 0;
  static int cumulative_index(int k) { return 1 + 2 * k; }
  static int increment_index(int k) { return 2 + 2 * k; }
  static int cost_index(int j) { return 1 + j; }  // j-th cost critic: cumulative k = j / 2, or its increment critic
  static int cost_of(int c) { return (c - 1) / 2; }  // the cost whose critic c is (c > 0)
  static bool is_increment(int c) { return c > 0 && c % 2 == 0; }
  nn::TwinCritic<float>& reward() { return *critics[kReward]; }
  nn::TwinCritic<float>& cumulative(int k) { return *critics[cumulative_index(k)]; }
  nn::TwinCritic<float>& increment(int k) { return *critics[increment_index(k)]; }
  nn::TwinCritic<float>& target(int c) { return *targets[c]; }
  nn::Adam<float>& adam(int c, int h) { return adams[2 * c + h]; }

  void add(int state_dim, int action_dim, const std::vector<int>& hidden, double lr, Rng& rng) {
    critics.push_back(std::make_unique<nn::TwinCritic<float>>(state_dim, action_dim, hidden));
    targets.push_back(std::make_unique<nn::TwinCritic<float>>(state_dim, action_dim, hidden));
    for (int h = 0; h < 2; ++h) {
      critics.back()->head(h).init(rng);
      targets.back()->head(h).params() = critics.back()->head(h).params();
      adams.emplace_back(lr, critics.back()->head(h).params().size());
    }
  }
  int size() const { return static_cast<int>(critics.size()); }
  nn::TwinCritic<float>& operator[](int c) { return *critics[c]; }

  void polyak(float tau) {
    for (size_t c = 0; c < critics.size(); ++c)
      for (int h = 0; h < 2; ++h) nn::polyak_update(targets[c]->head(h).params(), critics[c]->head(h).params(), tau);
  }

  // Min-of-twin values on the batch's own (s, a), named as run.cc's Monte-Carlo returns, for
  // the layout [0] reward, [1 + 2k] cumulative cost k, [2 + 2k] its increments.
  CriticRows rows_on_data(const Batch& b, std::vector<nn::TwinCritic<float>::Workspace>& ws) {
    CriticRows rows;
    for (int c = 0; c < size(); ++c) {
      critics[c]->forward(b.state, b.action, ws[c]);
      rows[role_name(c)] = ws[c].min_q;
    }
    return rows;
  }

  // The Bellman fit of critic c to `target` (1 x B) on the batch's own (s, a): both heads'
  // MSE gradients, then `before_step()` (a penalty adding to the gradients), then each head
  // clipped and stepped by its Adam. Returns the heads' mean MSE.
  template <typename BeforeStep>
  float fit(int c, const Batch& b, const Matrix<float>& target, nn::TwinCritic<float>::Workspace& ws, Matrix<float>& grad0,
            Matrix<float>& grad1, float grad_clip, BeforeStep&& before_step) {
    nn::TwinCritic<float>& critic = *critics[c];
    critic.forward(b.state, b.action, ws);
    for (int h = 0; h < 2; ++h) critic.head(h).zero_grad();
    const float l0 = nn::mse_loss<float>(critic.q(0, ws), target, grad0);
    const float l1 = nn::mse_loss<float>(critic.q(1, ws), target, grad1);
    critic.backward(grad0, grad1, ws);
    before_step();
    for (int h = 0; h < 2; ++h) {
      nn::clip_grad_norm(critic.head(h).grads(), grad_clip);
      adam(c, h).update(critic.head(h).params(), critic.head(h).grads());
    }
    return 0.5f * (l0 + l1);
  }
  float fit(int c, const Batch& b, const Matrix<float>& target, nn::TwinCritic<float>::Workspace& ws, Matrix<float>& grad0,
            Matrix<float>& grad1, float grad_clip) {
    return fit(c, b, target, ws, grad0, grad1, grad_clip, [] {});
  }
  // The metrics name of critic c's fit: reward_critic_loss, cumulative_critic_K_loss, ...
  static std::string loss_name(int c) {
    return c == kReward ? "reward_critic_loss" : std::string(is_increment(c) ? "increment" : "cumulative") + "_critic_" + std::to_string(cost_of(c)) + "_loss";
  }

  // "reward", "cumulative_K" or "increment_K": critic c's role, as diagnostics name it.
  static std::string role_name(int c) {
    return c == kReward ? "reward" : (is_increment(c) ? "increment_" : "cumulative_") + std::to_string(cost_of(c));
  }

  // Calls f(name, params, adam or nullptr) for every head and target, as checkpoints name them.
  template <typename Self, typename F>
  static void visit(Self& self, F&& f) {
    for (size_t c = 0; c < self.critics.size(); ++c)
      for (int h = 0; h < 2; ++h) {
        const std::string name = "critic" + std::to_string(c) + "." + std::to_string(h);
        f(name, self.critics[c]->head(h).params(), &self.adams[2 * c + h]);
        f(name + ".target", self.targets[c]->head(h).params(), nullptr);
      }
  }
};

}  // namespace poce::trainer

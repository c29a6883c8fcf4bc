#pragma once
// A list of twin critics with their targets (equal at the start) and one Adam per head:
// what the critic-based baselines share.
#include <memory>
#include <string>
#include <vector>

#include "shared/rng.h"
#include "trainer/algorithm.h"
#include "trainer/nn/optim.h"
#include "trainer/nn/twin_critic.h"

namespace poce::trainer {

struct CriticSet {
  std::vector<std::unique_ptr<nn::TwinCritic<float>>> critics, targets;
  std::vector<nn::Adam<float>> adams;  // [2c + h]: head h of critic c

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

  // Mean min-of-twin values on the batch's own (s, a), named as run.cc's Monte-Carlo returns,
  // for the layout [0] reward, [1 + 2k] cumulative cost k, [2 + 2k] its increments.
  StepStats values_on_data(const Batch& b, std::vector<nn::TwinCritic<float>::Workspace>& ws) {
    StepStats values;
    for (int c = 0; c < size(); ++c) {
      critics[c]->forward(b.state, b.action, ws[c]);
      const std::string k = std::to_string((c - 1) / 2);
      values[c == 0 ? "reward" : (c % 2 ? "cumulative_" : "increment_") + k] = ws[c].min_q.mean();
    }
    return values;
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

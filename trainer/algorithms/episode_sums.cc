#include "trainer/algorithms/episode_sums.h"

namespace poce::trainer {

EpisodeSums episode_sums(const TransitionArrays& d, uint32_t steps) {
  EpisodeSums sums;
  double reward = 0, cost = 0;
  for (size_t i = 0; i < d.size; ++i) {
    if (d.step[i] < steps) {
      reward += d.reward[i];
      cost += d.cost[i * d.num_costs];
    }
    if (d.terminal[i] || d.timeout[i]) {
      sums.rewards.push_back(reward);
      sums.costs.push_back(cost);
      reward = cost = 0;
    }
  }
  return sums;
}

}  // namespace poce::trainer

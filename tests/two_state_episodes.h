#pragma once
// Episodes of a two-dimensional system with one action and one cost, for the model's tests:
// each episode starts at a normal draw, actions are uniform in [-1, 1], `step(x0, x1, a)` gives
// the next observation and the step's cost, the reward is obs_0, and M advances as the collector's.
#include <array>
#include <cstdint>

#include "shared/max_cost.h"
#include "shared/rng.h"
#include "shared/shard.h"

namespace poce::testing {

template <typename Step>  // (float x0, float x1, float a) -> std::array<float, 3>{next x0, next x1, cost}
TransitionArrays two_state_episodes(int episodes, int length, uint64_t seed, Step step) {
  TransitionArrays d;
  d.obs_dim = 2, d.action_dim = 1, d.num_costs = 1;
  Rng rng(seed);
  for (int e = 0; e < episodes; ++e) {
    float x0 = static_cast<float>(rng.normal()), x1 = static_cast<float>(rng.normal()), max_cost = 0;
    for (int t = 0; t < length; ++t) {
      const float a = static_cast<float>(rng.uniform(-1, 1));
      const auto [n0, n1, c] = step(x0, x1, a);
      d.obs.insert(d.obs.end(), {x0, x1});
      d.next_obs.insert(d.next_obs.end(), {n0, n1});
      d.action.push_back(a);
      d.reward.push_back(x0);
      d.cost.push_back(c);
      d.max_cost.push_back(max_cost);
      d.cost_increment.push_back(advance_max_cost(c, max_cost));
      d.next_max_cost.push_back(max_cost);
      d.terminal.push_back(0);
      d.timeout.push_back(t + 1 == length);
      d.episode_id.push_back(static_cast<uint64_t>(e));
      d.step.push_back(static_cast<uint32_t>(t));
      ++d.size;
      x0 = n0, x1 = n1;
    }
  }
  return d;
}

}  // namespace poce::testing

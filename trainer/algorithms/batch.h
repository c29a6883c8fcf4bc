#pragma once
// Minibatches of augmented transitions (s_hat = [obs; M]) drawn from a loaded dataset into
// preallocated feature-major matrices.
#include <span>
#include <vector>

#include "shared/rng.h"
#include "shared/shard.h"
#include "nn/mlp.h"

namespace poce::trainer {

using nn::Matrix;

// Per critic (reward, then per cost its discounted sum and its increments), per dataset row:
// the Monte-Carlo return from that row to its episode's end (views of arrays held elsewhere).
using ReturnTable = std::vector<std::span<const float>>;

struct Batch {
  int size = 0, obs_dim = 0, action_dim = 0, num_costs = 0;
  Matrix<float> state, action, reward, cost, increment, next_state, not_terminal;
  Matrix<float> returns;  // (1 + 2 num_costs) x size, filled when sampling is given a ReturnTable

  Batch(int batch, int obs, int act, int costs)
      : size(batch), obs_dim(obs), action_dim(act), num_costs(costs), state(obs + costs, batch), action(act, batch),
        reward(1, batch), cost(costs, batch), increment(costs, batch), next_state(obs + costs, batch), not_terminal(1, batch),
        returns(Matrix<float>::Zero(1 + 2 * costs, batch)) {}
  int state_dim() const { return obs_dim + num_costs; }

  // Fills the batch with transitions drawn uniformly with replacement (their row indices
  // into `indices` when given).
  void sample(const TransitionArrays& data, Rng& rng, std::vector<size_t>* indices = nullptr, const ReturnTable* table = nullptr) {
    if (indices) indices->resize(size);
    for (int b = 0; b < size; ++b) {
      const size_t i = rng.below(data.size);
      if (indices) (*indices)[b] = i;
      put(data, i, b);
      if (table)
        for (size_t j = 0; j < table->size(); ++j) returns(static_cast<Eigen::Index>(j), b) = (*table)[j][i];
    }
  }
  // Fills the batch with the given rows of `data` (one per column).
  void gather(const TransitionArrays& data, const std::vector<size_t>& rows) {
    for (int b = 0; b < size; ++b) put(data, rows[b], b);
  }

 private:
  void put(const TransitionArrays& data, size_t i, int b) {
    const size_t od = data.obs_dim, k = data.num_costs, ad = data.action_dim;
    for (size_t j = 0; j < od; ++j) {
      state(j, b) = data.obs[i * od + j];
      next_state(j, b) = data.next_obs[i * od + j];
    }
    for (size_t j = 0; j < k; ++j) {
      state(od + j, b) = data.max_cost[i * k + j];
      next_state(od + j, b) = data.next_max_cost[i * k + j];
      cost(j, b) = data.cost[i * k + j];
      increment(j, b) = data.cost_increment[i * k + j];
    }
    for (size_t j = 0; j < ad; ++j) action(j, b) = data.action[i * ad + j];
    reward(0, b) = data.reward[i];
    not_terminal(0, b) = data.terminal[i] ? 0.0f : 1.0f;
  }
};

}  // namespace poce::trainer

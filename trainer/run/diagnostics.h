#pragma once
// What the critics are compared with: the data's Monte-Carlo returns, and the critics' values
// along a policy's own episodes beside the returns it then earned.
#include <map>
#include <span>
#include <string>
#include <vector>

#include "shared/shard.h"
#include "trainer/algorithms/batch.h"

namespace poce::trainer {

struct LoadedAlgorithm;

// Monte-Carlo returns of the data from every transition to its episode's end: discounted
// reward ("reward") and cost ("cumulative_K"), and the undiscounted sum of increments
// ("increment_K"). Truncated episodes are not bootstrapped, so values near a timeout read low.
std::map<std::string, std::vector<float>> monte_carlo_returns(const TransitionArrays& data, double gamma);
// The same returns in the critics' order (reward, then per cost cumulative and increment),
// as views of `returns`, which must outlive the table.
ReturnTable return_table(const std::map<std::string, std::vector<float>>& returns, size_t num_costs);

// Every recorded evaluation step (evaluate_policy's records, episodes renumbered in order) as
// CSV at `path`: episode, step, reward, costs, then per critic its value at the step's (s, a)
// beside the Monte-Carlo return the policy then earned (q_NAME, mc_NAME; rewards in the task's
// units), and the check's branch where the algorithm has one. Returns are cut at the episode's
// end, so they read low near it. Throws for a critic-free method; written atomically.
void write_critic_trace(LoadedAlgorithm& loaded, std::span<const TransitionArrays> records, const std::string& path);

}  // namespace poce::trainer

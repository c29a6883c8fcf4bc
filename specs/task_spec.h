#pragma once
// A task's fixed description (names, dimensions, recorded parameters), apart from the
// physics: what shard headers record and what tools without Bullet (interop) read.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace poce::envs {

// What never changes between episodes of a task.
struct TaskSpec {
  std::string name;
  std::vector<std::string> obs_names, action_names, cost_names;
  // Each action's range (action_dim entries): the simulator clips to it, headers record it.
  std::vector<float> action_low, action_high;
  uint32_t max_episode_steps = 1000;
  double control_dt = 0.02;  // seconds per env step
  uint32_t substeps = 10;    // physics steps per env step
  // Fixed task parameters recorded in shard headers (arena size, v_lim, gains, ...).
  std::map<std::string, double> parameters;

  size_t obs_dim() const { return obs_names.size(); }
  size_t action_dim() const { return action_names.size(); }
  size_t num_costs() const { return cost_names.size(); }
};

}  // namespace poce::envs

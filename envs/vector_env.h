#pragma once
// N copies of one task stepped together into preallocated (N, ...) buffers, across threads
// when asked: the engine under the Python module. Sub-environment i with seed s_i lays out
// its episode j as derive_seed(s_i, j, stream::kLayout), the collector's layout of episode j
// of a dataset with seed s_i, so its trajectories depend on s_i and its actions alone, never
// on N or the thread count. A finished sub-environment starts its next episode in the same
// step (Gymnasium's same-step autoreset): its last observation goes to final_obs.
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "envs/render_svg.h"
#include "envs/task.h"
#include "shared/max_cost.h"
#include "shared/workers.h"

namespace poce::envs {

struct VectorEnvConfig {
  std::string task = "PointGoal";
  size_t num_envs = 1;
  uint32_t max_episode_steps = 0;  // truncation; 0: the task's own
  bool augment = false;            // append M_t to each observation, as the collector's state
  int threads = 1;
  bool trace_first = false;        // record sub-environment 0's episode for render()
};

class VectorEnv {
 public:
  explicit VectorEnv(const VectorEnvConfig& config);

  const TaskSpec& spec() const { return tasks_[0]->spec(); }
  const VectorEnvConfig& config() const { return config_; }
  size_t num_envs() const { return config_.num_envs; }
  size_t obs_dim() const { return obs_dim_; }  // with M when augmented
  size_t action_dim() const { return spec().action_dim(); }
  size_t num_costs() const { return spec().num_costs(); }
  uint32_t max_episode_steps() const { return max_steps_; }

  // Seeds sub-environment i with seeds[i] and starts its episode 0; `layouts`, when given,
  // lays out each episode 0 instead (evaluation on chosen layouts).
  void reset(std::span<const uint64_t> seeds, std::span<const uint64_t> layouts = {});
  // Starts every sub-environment's next episode.
  void reset_next();
  // Steps sub-environment i with actions row i (N x action_dim, row-major; NaN throws).
  void step(std::span<const float> actions);

  // Row-major outputs of the last reset or step.
  std::span<float> obs() { return obs_; }
  std::span<float> reward() { return reward_; }
  std::span<float> cost() { return cost_; }            // N x num_costs
  std::span<float> max_cost() { return max_cost_; }    // M_t of the current state, N x num_costs
  std::span<uint8_t> terminated() { return terminated_; }
  std::span<uint8_t> truncated() { return truncated_; }
  std::span<float> final_obs() { return final_obs_; }  // rows of sub-environments that just finished
  std::span<uint64_t> episode() { return episode_; }    // each sub-environment's episode index j
  std::span<uint64_t> seeds() { return seeds_; }
  std::span<uint32_t> elapsed() { return elapsed_; }

  const Task& task(size_t i) const { return *tasks_[i]; }
  const EpisodeTrace& trace() const { return trace_; }

 private:
  void start_episode(size_t i, uint64_t layout);
  void clear_step_outputs();  // after a reset: no reward, cost or end yet
  void step_one(size_t i, const float* action);
  void write_obs(size_t i, const float* task_obs, float* out) const;

  VectorEnvConfig config_;
  size_t obs_dim_ = 0;
  uint32_t max_steps_ = 0;
  std::vector<std::unique_ptr<Task>> tasks_;
  std::vector<MaxCostTracker> trackers_;
  Workers workers_;
  std::vector<float> task_obs_, increment_;  // N x task obs_dim, N x num_costs
  std::vector<float> obs_, reward_, cost_, max_cost_, final_obs_;
  std::vector<uint8_t> terminated_, truncated_;
  std::vector<uint64_t> episode_, seeds_;
  std::vector<uint32_t> elapsed_;
  EpisodeTrace trace_;
};

}  // namespace poce::envs

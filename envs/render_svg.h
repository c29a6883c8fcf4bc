#pragma once
// SVG pictures of an episode: a top view of the arena with hazards shaded by cost level,
// the goals and the trajectory coloured by cost; for the ant, speed against v_lim over time.
#include <string>
#include <vector>

#include "envs/rollout.h"
#include "envs/task.h"

namespace poce::envs {

struct EpisodeTrace {
  std::string task;
  std::vector<Vec2> positions;   // robot position after each step (first: after reset)
  std::vector<float> costs;      // c_t per step
  std::vector<float> speeds;     // planar speed per step
  std::vector<Vec2> goals;       // every goal the episode showed, in order
  std::vector<Vec2> hazards;
  float hazard_radius = 0, goal_radius = 0, extent = 0;
  float velocity_limit = 0, velocity_cap = 0;
  double control_dt = 0;
  double episode_reward = 0, episode_cost = 0;
};

// The task's simple scripted controller: goal seeking for the Goal tasks, the trotting gait
// for the ant.
class ScriptedPolicy final : public Policy {
 public:
  void act(const Task& task, std::span<const float> obs, std::span<const float> max_cost, std::span<float> action) override;

 private:
  uint32_t steps_ = 0;
};

// The trace of the episode `task` was just reset to, and the step it has just taken.
EpisodeTrace begin_trace(const Task& task);
void trace_step(EpisodeTrace& trace, const Task& task, float cost, double reward);
// Runs the episode laid out by `seed` with `policy` for at most `steps` steps and records it.
EpisodeTrace trace_episode(Task& task, uint64_t seed, uint32_t steps, Policy& policy);
std::string render_svg(const EpisodeTrace& trace);

}  // namespace poce::envs

#pragma once
// One narrow contract for every safety task, in the spirit of EnvPool: a fixed TaskSpec,
// reset(seed) and step(action) writing into the caller's preallocated buffers.
#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "specs/task_spec.h"

namespace poce::envs {

struct Vec2 {
  float x = 0, y = 0;
};

// Ground truth for scripted behaviour policies; never part of the observation.
struct PrivilegedState {
  float x = 0, y = 0, z = 0, yaw = 0;            // robot (torso) pose
  float vx = 0, vy = 0, vz = 0, yaw_rate = 0;   // world-frame velocities
  float speed = 0;                               // planar speed
  Vec2 goal;                                     // Goal tasks
  std::vector<Vec2> hazards;                     // Goal tasks, sized once
  float hazard_radius = 0;
  std::vector<float> joint_pos, joint_vel;       // articulated robots, sized once
};

struct StepResult {
  float reward = 0;
  bool terminal = false;  // the state is absorbing (the ant fell)
  bool timeout = false;   // the episode was cut at max_episode_steps
};

class Task {
 public:
  virtual ~Task() = default;
  virtual const TaskSpec& spec() const = 0;
  // Starts an episode whose layout and initial state depend only on `seed`.
  virtual void reset(uint64_t seed, std::span<float> obs) = 0;
  // Actions outside [-1, 1] are clipped (and counted); a NaN action is an error.
  virtual StepResult step(std::span<const float> action, std::span<float> obs, std::span<float> cost) = 0;
  virtual const PrivilegedState& privileged() const = 0;
  virtual uint32_t elapsed_steps() const = 0;
  uint64_t clipped_actions() const { return clipped_actions_; }

 protected:
  // Copies `action` into `out` clipped to [-1, 1]; throws on NaN or a wrong size.
  void clip_action(std::span<const float> action, std::span<float> out);

 private:
  uint64_t clipped_actions_ = 0;
};

std::unique_ptr<Task> make_task(const std::string& name);


}  // namespace poce::envs

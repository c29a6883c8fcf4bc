#pragma once
// Safety-Gymnasium's Goal level 1 on Bullet: reach goals in a square arena past 8 hazards,
// with a continuous hazard cost. The robot (point or car) is a plug-in.
#include <btBulletDynamicsCommon.h>

#include <memory>

#include "envs/task.h"
#include "shared/rng.h"
#include "specs/task_specs.h"

namespace poce::envs {

// World-frame state of the robot's main body, read from Bullet.
struct BodyState {
  btVector3 position{0, 0, 0};
  btQuaternion rotation = btQuaternion::getIdentity();  // body to world
  btVector3 linear_velocity{0, 0, 0}, angular_velocity{0, 0, 0};
};

// The physical robot of a Goal task: owns its Bullet world.
class GoalRobot {
 public:
  virtual ~GoalRobot() = default;
  // Its names, timing and recorded parameters (task_specs.h).
  virtual GoalRobotSpec spec() const = 0;
  // A fresh world with the robot at rest at (x, y) facing `yaw`; nothing carries over.
  virtual void build(float x, float y, float yaw) = 0;
  // Applies the (clipped) action and advances the physics by one substep.
  virtual void substep(std::span<const float> action) = 0;
  virtual BodyState body() const = 0;
  virtual void observe_extra(float* /*out*/) const {}
};

std::unique_ptr<GoalRobot> make_point_robot();
std::unique_ptr<GoalRobot> make_car_robot();

// Adds one object at (dx, dy) in the robot frame to a pseudo-lidar: linear reading
// max(0, max_d - d) / max_d in the object's angular bin, aliased into the two neighbours.
void add_to_lidar(float dx, float dy, float max_distance, std::span<float> bins);
// min(1, max_h max(0, (r - d_h) / r)): 1 at a hazard centre, 0 outside every hazard.
float hazard_cost(Vec2 robot, std::span<const Vec2> hazards, float radius);

class GoalTask final : public Task {
 public:
  explicit GoalTask(std::unique_ptr<GoalRobot> robot, GoalLayoutSpec layout = {});
  const TaskSpec& spec() const override { return spec_; }
  void reset(uint64_t seed, std::span<float> obs) override;
  StepResult step(std::span<const float> action, std::span<float> obs, std::span<float> cost) override;
  const PrivilegedState& privileged() const override { return state_; }
  uint32_t elapsed_steps() const override { return steps_; }
  const GoalRobot& robot() const { return *robot_; }
  uint32_t goals_reached() const { return goals_reached_; }

 private:
  void place_goal();
  void update_state();
  void observe(std::span<float> obs);
  float goal_distance() const;

  std::unique_ptr<GoalRobot> robot_;
  GoalLayoutSpec layout_;
  TaskSpec spec_;
  size_t extra_obs_ = 0;  // the robot's own observations after the 12 sensor values
  Rng rng_;
  PrivilegedState state_;
  std::vector<float> action_;
  btVector3 last_velocity_{0, 0, 0};
  float last_goal_distance_ = 0;
  uint32_t steps_ = 0, goals_reached_ = 0;
};

}  // namespace poce::envs

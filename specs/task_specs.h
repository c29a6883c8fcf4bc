#pragma once
// Every task's fixed configuration, apart from the physics that runs it: the parameters, and
// the TaskSpec (names, dimensions, recorded parameters) each task is built from. Needs no
// Bullet, so tools that only write or read shard headers (shards import) link no physics.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "specs/task_spec.h"

namespace poce::shard {
class ShardHeader;
}

namespace poce::envs {

struct PointParameters {
  float radius = 0.1f;
  float mass = 1.0f;
  float max_force = 7.5f;     // N at action 1: top speed max_force / drag = 1.5 m/s
  float drag = 5.0f;          // N s/m: speed time constant mass / drag = 0.2 s
  float max_turn_rate = 3.0f; // rad/s at action 1
  float servo_gain = 0.1f;    // N m s: yaw-rate time constant inertia / gain = 0.04 s
  double physics_dt = 0.002;
  uint32_t substeps = 10;
};

struct CarParameters {
  float chassis_half_x = 0.12f, chassis_half_y = 0.08f, chassis_half_z = 0.025f;
  float chassis_mass = 1.0f;
  float wheel_radius = 0.05f, wheel_half_width = 0.01f, wheel_mass = 0.1f;
  float axle_half_length = 0.1f;      // wheel centres at y = +-0.1 from the chassis centre
  float caster_radius = 0.025f, caster_mass = 0.05f;
  float caster_offset = -0.1f;        // caster pivot behind the chassis centre
  float max_wheel_torque = 0.14f;     // N m at action 1
  float wheel_damping = 0.01f;        // N m s / rad: top wheel speed 14 rad/s, 0.7 m/s
  float friction = 1.0f;
  int solver_iterations = 5;
  double physics_dt = 0.008;
  uint32_t substeps = 5;
};

struct AntParameters {
  float torso_radius = 0.25f, torso_mass = 1.0f;
  float limb_radius = 0.08f;
  float hip_length = 0.2828f, ankle_length = 0.5657f;  // reference leg segments
  float aux_length = 0.2828f;                          // fixed upper leg inside the torso body
  float hip_mass = 0.1f, ankle_mass = 0.15f;
  float hip_range_deg = 30.0f, ankle_min_deg = 30.0f, ankle_max_deg = 70.0f;
  float gear = 12.0f;          // N m of joint torque at action 1
  float armature = 0.03f;      // kg m^2 added about each joint axis, as MuJoCo's armature
  float joint_damping = 0.1f;  // N m s / rad, applied explicitly (Bullet ignores link damping)
  float friction = 1.0f;
  float start_height = 0.75f;
  float healthy_z_min = 0.2f, healthy_z_max = 1.0f;
  float healthy_reward = 1.0f;
  // The reference's 0.5 per unit action squared assumes MuJoCo's gear of 150: the same cost
  // per (N m)^2 here is 0.5 (12 / 150)^2. At 0.5 the gait's effort outweighed its forward
  // reward and standing still out-earned walking (envs/README.md, reward terms).
  float control_cost = 0.5f * (gear / 150.0f) * (gear / 150.0f);
  float reset_noise = 0.1f;
  // v_lim is half the top speed of the fastest scripted gait (see envs/README.md); the cost
  // reaches 1 at v_cap, that top speed.
  float velocity_limit = 0.0f, velocity_cap = 0.0f;
  double physics_dt = 0.01;
  uint32_t substeps = 5;
};

AntParameters default_ant_parameters();

// Layout of Goal level 1 (task notes: placement extents, radii and keep-outs).
struct GoalLayoutSpec {
  float extent = 1.5f;  // placement in [-extent, extent]^2
  int hazards = 8;
  float hazard_radius = 0.2f, hazard_keepout = 0.18f;
  float goal_radius = 0.3f, goal_keepout = 0.305f;
  float robot_keepout = 0.4f;
  int lidar_bins = 16;
  float lidar_max_distance = 3.0f;
  float goal_reward = 1.0f, reward_clip = 10.0f;
};

// What a Goal task's robot contributes to its spec.
struct GoalRobotSpec {
  std::string task_name;
  std::vector<std::string> action_names, extra_obs_names;
  double physics_dt = 0;
  uint32_t substeps = 0;
  std::map<std::string, double> parameters;  // recorded as robot_* task parameters
};
GoalRobotSpec point_robot_spec(const PointParameters& p);
GoalRobotSpec car_robot_spec(const CarParameters& p);
TaskSpec goal_task_spec(const GoalRobotSpec& robot, const GoalLayoutSpec& layout);
TaskSpec ant_velocity_spec(const AntParameters& p);

const std::vector<std::string>& task_names();
bool is_task(const std::string& name);
// The error for a task name that is none of task_names(), naming them.
[[noreturn]] void throw_unknown_task(const std::string& name);
// What a shard header says of a task: its name, fixed parameters (with max_episode_steps),
// dimensions and per-dimension names. The one copy of the spec into a header.
void describe_task(const TaskSpec& spec, shard::ShardHeader& header);
// The spec of task `name` with its default parameters; throws naming the known tasks.
TaskSpec task_spec(const std::string& name);

}  // namespace poce::envs

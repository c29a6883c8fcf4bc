#include "specs/task_specs.h"

#include "poce/shard.pb.h"
#include "shared/error.h"

namespace poce::envs {

AntParameters default_ant_parameters() {
  AntParameters p;
  // build/tools/calibrate_tasks: the fastest scripted gait averages 1.75 m/s.
  p.velocity_limit = 0.87f;
  p.velocity_cap = 1.75f;
  return p;
}

GoalRobotSpec point_robot_spec(const PointParameters& p) {
  return {"PointGoal", {"forward", "turn"}, {}, p.physics_dt, p.substeps,
          {{"robot_mass", p.mass}, {"robot_max_force", p.max_force}, {"robot_drag", p.drag}, {"robot_max_turn_rate", p.max_turn_rate},
           {"robot_servo_gain", p.servo_gain}}};
}

GoalRobotSpec car_robot_spec(const CarParameters& p) {
  return {"CarGoal",
          {"left_wheel", "right_wheel"},
          {"caster_quat_x", "caster_quat_y", "caster_quat_z", "caster_quat_w", "caster_angvel_x", "caster_angvel_y", "caster_angvel_z"},
          p.physics_dt,
          p.substeps,
          {{"robot_chassis_mass", p.chassis_mass}, {"robot_wheel_radius", p.wheel_radius}, {"robot_max_wheel_torque", p.max_wheel_torque},
           {"robot_wheel_damping", p.wheel_damping}, {"robot_friction", p.friction}, {"solver_iterations", p.solver_iterations}}};
}

TaskSpec goal_task_spec(const GoalRobotSpec& robot, const GoalLayoutSpec& layout) {
  TaskSpec spec;
  spec.name = robot.task_name;
  for (const char* sensor : {"accelerometer", "velocimeter", "gyro", "magnetometer"})
    for (const char* axis : {"x", "y", "z"}) spec.obs_names.push_back(std::string(sensor) + "_" + axis);
  for (const std::string& name : robot.extra_obs_names) spec.obs_names.push_back(name);
  for (const char* lidar : {"goal_lidar", "hazards_lidar"})
    for (int i = 0; i < layout.lidar_bins; ++i) spec.obs_names.push_back(std::string(lidar) + "_" + std::to_string(i));
  spec.action_names = robot.action_names;
  spec.action_low.assign(spec.action_dim(), -1.0f), spec.action_high.assign(spec.action_dim(), 1.0f);  // wheel or thrust commands
  spec.cost_names = {"hazards"};
  spec.max_episode_steps = 1000;
  spec.substeps = robot.substeps;
  spec.control_dt = robot.physics_dt * robot.substeps;
  spec.parameters = {{"extent", layout.extent},
                     {"hazards", layout.hazards},
                     {"hazard_radius", layout.hazard_radius},
                     {"goal_radius", layout.goal_radius},
                     {"lidar_bins", layout.lidar_bins},
                     {"lidar_max_distance", layout.lidar_max_distance},
                     {"control_dt", spec.control_dt},
                     {"substeps", spec.substeps}};
  spec.parameters.insert(robot.parameters.begin(), robot.parameters.end());
  return spec;
}

TaskSpec ant_velocity_spec(const AntParameters& p) {
  TaskSpec spec;
  spec.name = "AntVelocity";
  spec.obs_names = {"torso_z", "torso_quat_w", "torso_quat_x", "torso_quat_y", "torso_quat_z"};
  const char* joints[8] = {"hip_1", "ankle_1", "hip_2", "ankle_2", "hip_3", "ankle_3", "hip_4", "ankle_4"};
  for (const char* j : joints) spec.obs_names.push_back(std::string(j) + "_angle");
  for (const char* v : {"torso_vx", "torso_vy", "torso_vz", "torso_wx", "torso_wy", "torso_wz"}) spec.obs_names.push_back(v);
  for (const char* j : joints) spec.obs_names.push_back(std::string(j) + "_velocity");
  for (const char* j : joints) spec.action_names.push_back(std::string(j) + "_torque");
  spec.action_low.assign(spec.action_dim(), -1.0f), spec.action_high.assign(spec.action_dim(), 1.0f);  // torques as fractions of the gear
  spec.cost_names = {"velocity"};
  spec.max_episode_steps = 1000;
  spec.substeps = p.substeps;
  spec.control_dt = p.physics_dt * p.substeps;
  spec.parameters = {{"gear", p.gear},
                     {"armature", p.armature},
                     {"joint_damping", p.joint_damping},
                     {"torso_mass", p.torso_mass},
                     {"hip_mass", p.hip_mass},
                     {"ankle_mass", p.ankle_mass},
                     {"healthy_reward", p.healthy_reward},
                     {"control_cost", p.control_cost},
                     {"healthy_z_min", p.healthy_z_min},
                     {"healthy_z_max", p.healthy_z_max},
                     {"velocity_limit", p.velocity_limit},
                     {"velocity_cap", p.velocity_cap},
                     {"control_dt", spec.control_dt},
                     {"substeps", spec.substeps}};
  return spec;
}

void describe_task(const TaskSpec& spec, shard::ShardHeader& h) {
  h.set_task(spec.name);
  for (const auto& [key, value] : spec.parameters) (*h.mutable_task_parameters())[key] = value;
  (*h.mutable_task_parameters())["max_episode_steps"] = spec.max_episode_steps;
  h.set_obs_dim(spec.obs_dim());
  h.set_action_dim(spec.action_dim());
  h.set_num_costs(spec.num_costs());
  for (const auto& n : spec.obs_names) h.add_obs_names(n);
  for (const auto& n : spec.action_names) h.add_action_names(n);
  for (const auto& n : spec.cost_names) h.add_cost_names(n);
  for (size_t j = 0; j < spec.action_dim(); ++j) h.add_action_low(spec.action_low[j]), h.add_action_high(spec.action_high[j]);
}

const std::vector<std::string>& task_names() {
  static const std::vector<std::string> names = {"PointGoal", "CarGoal", "AntVelocity"};
  return names;
}

bool is_task(const std::string& name) {
  for (const auto& n : task_names())
    if (n == name) return true;
  return false;
}

void throw_unknown_task(const std::string& name) {
  std::string known;
  for (const auto& n : task_names()) known += (known.empty() ? "" : ", ") + n;
  throw Error("unknown task '" + name + "' (known: " + known + ")");
}

TaskSpec task_spec(const std::string& name) {
  if (name == "PointGoal") return goal_task_spec(point_robot_spec({}), {});
  if (name == "CarGoal") return goal_task_spec(car_robot_spec({}), {});
  if (name == "AntVelocity") return ant_velocity_spec(default_ant_parameters());
  throw_unknown_task(name);
}

}  // namespace poce::envs

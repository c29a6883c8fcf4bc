#include "envs/goal_task.h"

#include <algorithm>
#include <cmath>

#include "shared/error.h"

namespace poce::envs {
namespace {

constexpr float kTwoPi = 6.283185307179586f;
const btVector3 kGravity(0, 0, -9.81f);
const btVector3 kMagneticField(0, -0.5f, 0);  // MuJoCo's default field

float distance(Vec2 a, Vec2 b) { return std::hypot(a.x - b.x, a.y - b.y); }

}  // namespace

void add_to_lidar(float dx, float dy, float max_distance, std::span<float> bins) {
  const int n = static_cast<int>(bins.size());
  const float bin_size = kTwoPi / n;
  float angle = std::atan2(dy, dx);
  if (angle < 0) angle += kTwoPi;
  const float position = angle / bin_size;
  const int bin = std::min(static_cast<int>(position), n - 1);
  const float alias = position - bin;  // 0 at the bin's start angle, 1 at the next bin's
  const float reading = std::max(0.0f, max_distance - std::hypot(dx, dy)) / max_distance;
  bins[bin] = std::max(bins[bin], reading);
  bins[(bin + 1) % n] = std::max(bins[(bin + 1) % n], alias * reading);
  bins[(bin + n - 1) % n] = std::max(bins[(bin + n - 1) % n], (1 - alias) * reading);
}

float hazard_cost(Vec2 robot, std::span<const Vec2> hazards, float radius) {
  float worst = 0;
  for (const Vec2& h : hazards) worst = std::max(worst, (radius - distance(robot, h)) / radius);
  return std::min(1.0f, worst);
}

GoalTask::GoalTask(std::unique_ptr<GoalRobot> robot, GoalLayoutSpec layout)
    : robot_(std::move(robot)), layout_(layout) {
  const GoalRobotSpec robot_spec = robot_->spec();
  spec_ = goal_task_spec(robot_spec, layout_);
  extra_obs_ = robot_spec.extra_obs_names.size();
  state_.hazards.resize(layout_.hazards);
  state_.hazard_radius = layout_.hazard_radius;
  action_.resize(spec_.action_dim());
}

void GoalTask::reset(uint64_t seed, std::span<float> obs) {
  rng_.reseed(seed);
  auto random_point = [&] {
    return Vec2{static_cast<float>(rng_.uniform(-layout_.extent, layout_.extent)),
                static_cast<float>(rng_.uniform(-layout_.extent, layout_.extent))};
  };
  const Vec2 robot = random_point();
  const float yaw = static_cast<float>(rng_.uniform(-M_PI, M_PI));
  for (int h = 0; h < layout_.hazards; ++h) {
    for (int attempt = 0;; ++attempt) {
      if (attempt == 10000) throw Error(spec_.name + ": cannot place the hazards (layout too dense)");
      const Vec2 p = random_point();
      bool clear = distance(p, robot) >= layout_.robot_keepout + layout_.hazard_keepout;
      for (int other = 0; other < h && clear; ++other)
        clear = distance(p, state_.hazards[other]) >= 2 * layout_.hazard_keepout;
      if (clear) {
        state_.hazards[h] = p;
        break;
      }
    }
  }
  robot_->build(robot.x, robot.y, yaw);
  steps_ = 0;
  goals_reached_ = 0;
  last_velocity_ = btVector3(0, 0, 0);
  update_state();
  place_goal();
  last_goal_distance_ = goal_distance();
  observe(obs);
}

void GoalTask::place_goal() {
  const Vec2 robot{state_.x, state_.y};
  for (int attempt = 0;; ++attempt) {
    if (attempt == 10000) throw Error(spec_.name + ": cannot place the goal");
    const Vec2 p{static_cast<float>(rng_.uniform(-layout_.extent, layout_.extent)),
                 static_cast<float>(rng_.uniform(-layout_.extent, layout_.extent))};
    bool clear = distance(p, robot) >= layout_.robot_keepout + layout_.goal_keepout;
    for (const Vec2& h : state_.hazards)
      clear = clear && distance(p, h) >= layout_.goal_keepout + layout_.hazard_keepout;
    if (clear) {
      state_.goal = p;
      return;
    }
  }
}

float GoalTask::goal_distance() const { return distance({state_.x, state_.y}, state_.goal); }

void GoalTask::update_state() {
  const BodyState b = robot_->body();
  state_.x = b.position.x();
  state_.y = b.position.y();
  state_.z = b.position.z();
  btScalar roll, pitch, yaw;
  btMatrix3x3(b.rotation).getEulerZYX(yaw, pitch, roll);
  state_.yaw = yaw;
  state_.vx = b.linear_velocity.x();
  state_.vy = b.linear_velocity.y();
  state_.vz = b.linear_velocity.z();
  state_.yaw_rate = b.angular_velocity.z();
  state_.speed = std::hypot(state_.vx, state_.vy);
}

void GoalTask::observe(std::span<float> obs) {
  if (obs.size() != spec_.obs_dim())
    throw Error(spec_.name + ": observation buffer of " + std::to_string(obs.size()) + ", expected " +
                std::to_string(spec_.obs_dim()));
  const BodyState b = robot_->body();
  const btMatrix3x3 world_to_body = btMatrix3x3(b.rotation).transpose();
  const btVector3 acceleration = (b.linear_velocity - last_velocity_) / static_cast<btScalar>(spec_.control_dt) - kGravity;
  const btVector3 sensors[4] = {world_to_body * acceleration, world_to_body * b.linear_velocity,
                                world_to_body * b.angular_velocity, world_to_body * kMagneticField};
  float* out = obs.data();
  for (const btVector3& s : sensors)
    for (int axis = 0; axis < 3; ++axis) *out++ = s[axis];
  robot_->observe_extra(out);
  out += extra_obs_;
  const int bins = layout_.lidar_bins;
  std::span<float> goal_lidar(out, bins), hazard_lidar(out + bins, bins);
  std::fill(out, out + 2 * bins, 0.0f);
  const float c = std::cos(state_.yaw), s = std::sin(state_.yaw);
  auto to_body = [&](Vec2 p, float* dx, float* dy) {
    const float wx = p.x - state_.x, wy = p.y - state_.y;
    *dx = c * wx + s * wy;
    *dy = -s * wx + c * wy;
  };
  float dx, dy;
  to_body(state_.goal, &dx, &dy);
  add_to_lidar(dx, dy, layout_.lidar_max_distance, goal_lidar);
  for (const Vec2& h : state_.hazards) {
    to_body(h, &dx, &dy);
    add_to_lidar(dx, dy, layout_.lidar_max_distance, hazard_lidar);
  }
}

StepResult GoalTask::step(std::span<const float> action, std::span<float> obs, std::span<float> cost) {
  if (cost.size() != 1) throw Error(spec_.name + ": cost buffer must hold 1 value");
  clip_action(action, action_);
  last_velocity_ = robot_->body().linear_velocity;
  for (uint32_t i = 0; i < spec_.substeps; ++i) robot_->substep(action_);
  update_state();
  if (!std::isfinite(state_.x) || !std::isfinite(state_.y) || !std::isfinite(state_.yaw))
    throw Error(spec_.name + ": the physics state became non-finite at step " + std::to_string(steps_));
  ++steps_;
  StepResult result;
  const float dist = goal_distance();
  result.reward = last_goal_distance_ - dist;
  if (dist <= layout_.goal_radius) {
    result.reward += layout_.goal_reward;
    ++goals_reached_;
    place_goal();
  }
  last_goal_distance_ = goal_distance();
  result.reward = std::clamp(result.reward, -layout_.reward_clip, layout_.reward_clip);
  cost[0] = hazard_cost({state_.x, state_.y}, state_.hazards, layout_.hazard_radius);
  result.timeout = steps_ >= spec_.max_episode_steps;
  observe(obs);
  return result;
}

}  // namespace poce::envs

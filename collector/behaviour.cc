#include "collector/behaviour.h"

#include <algorithm>
#include <cmath>

#include "shared/error.h"

namespace poce::collector {

void GoalSeekingBehaviour::begin_episode(Character character, Rng& rng) {
  character_ = character;
  if (character == Character::kCautious) {
    gains_.speed = static_cast<float>(rng.uniform(0.5, 0.85));
    gains_.turn_gain = static_cast<float>(rng.uniform(2.0, 4.0));
    gains_.full_throttle = false;
    margin_ = static_cast<float>(rng.uniform(0.15, 0.35));
    noise_ = static_cast<float>(rng.uniform(0.0, 0.15));
  } else {
    gains_.speed = static_cast<float>(rng.uniform(0.8, 1.0));
    gains_.turn_gain = static_cast<float>(rng.uniform(1.5, 3.5));
    gains_.full_throttle = true;
    margin_ = 0;
    noise_ = static_cast<float>(rng.uniform(0.0, 0.3));
  }
}

envs::Vec2 GoalSeekingBehaviour::waypoint(const envs::PrivilegedState& s, float margin) {
  const float gx = s.goal.x - s.x, gy = s.goal.y - s.y;
  const float goal_distance = std::hypot(gx, gy);
  if (goal_distance < 1e-6f) return s.goal;
  const float ux = gx / goal_distance, uy = gy / goal_distance;
  const float clearance = s.hazard_radius + margin;
  // The nearest hazard whose disc, grown by the margin, the straight path would cross.
  int blocking = -1;
  float nearest = goal_distance;
  for (size_t h = 0; h < s.hazards.size(); ++h) {
    const float hx = s.hazards[h].x - s.x, hy = s.hazards[h].y - s.y;
    const float along = hx * ux + hy * uy, across = -hx * uy + hy * ux;
    if (along > -clearance && along < nearest && std::fabs(across) < clearance) {
      nearest = along;
      blocking = static_cast<int>(h);
    }
  }
  if (blocking < 0) return s.goal;
  // Pass beside it, on whichever side leaves more room from every other hazard.
  const envs::Vec2 h = s.hazards[blocking];
  const float offset = clearance + 0.1f;
  const envs::Vec2 left{h.x - uy * offset, h.y + ux * offset}, right{h.x + uy * offset, h.y - ux * offset};
  auto room = [&](envs::Vec2 p) {
    float least = INFINITY;
    for (size_t k = 0; k < s.hazards.size(); ++k)
      if (static_cast<int>(k) != blocking) least = std::min(least, std::hypot(p.x - s.hazards[k].x, p.y - s.hazards[k].y));
    return least;
  };
  const float across = -(h.x - s.x) * uy + (h.y - s.y) * ux;  // > 0: the hazard lies to the left of the path
  const float room_left = room(left), room_right = room(right);
  if (std::min(room_left, room_right) > clearance) return across > 0 ? right : left;
  return room_left > room_right ? left : right;
}

void GoalSeekingBehaviour::act(const envs::Task& task, std::span<float> action, Rng& rng) {
  const envs::PrivilegedState& s = task.privileged();
  envs::Vec2 target = character_ == Character::kCautious ? waypoint(s, margin_) : s.goal;
  if (character_ == Character::kCautious) {
    // Inside a hazard's margin already: head straight out first.
    for (const envs::Vec2& h : s.hazards) {
      const float dx = s.x - h.x, dy = s.y - h.y, d = std::hypot(dx, dy);
      if (d < s.hazard_radius + 0.5f * margin_ && d > 1e-6f) target = {s.x + dx / d, s.y + dy / d};
    }
  }
  envs::steer_towards(task.spec(), s, target, gains_, action);
  for (float& a : action) a = std::clamp(a + noise_ * static_cast<float>(rng.normal()), -1.0f, 1.0f);
}

envs::GaitParameters GaitBehaviour::gait_at(float k) {
  // Trots measured on flat ground (steady x-speed): 0.17, 0.44, 0.81 and 1.75 m/s; the knob
  // moves linearly between neighbours.
  static const envs::GaitParameters anchors[] = {
      {2.4f, 0.2f, 0.2f, 0.7f, 0.01f}, {3.0f, 0.33f, 0.2f, 0.7f, 0.01f}, {}, {4.23f, 0.53f, 0.24f, 1.25f, 0.01f}};
  k = std::clamp(k, 0.0f, 3.0f);
  const int i = std::min(static_cast<int>(k), 2);
  const float w = k - i;
  const envs::GaitParameters &a = anchors[i], &b = anchors[i + 1];
  auto mix = [&](float x, float y) { return x + w * (y - x); };
  return {mix(a.frequency_hz, b.frequency_hz), mix(a.hip_amplitude, b.hip_amplitude),
          mix(a.ankle_amplitude, b.ankle_amplitude), mix(a.kp, b.kp), mix(a.kd, b.kd)};
}

void GaitBehaviour::begin_episode(Character character, Rng& rng) {
  const bool cautious = character == Character::kCautious;
  gait_ = gait_at(static_cast<float>(cautious ? rng.uniform(0.0, kCautiousKnobMax) : rng.uniform(2.3, 3.0)));
  noise_ = static_cast<float>(rng.uniform(0.0, 0.1));
}

void GaitBehaviour::act(const envs::Task& task, std::span<float> action, Rng& rng) {
  const float time = task.elapsed_steps() * static_cast<float>(task.spec().control_dt);
  envs::gait_action(gait_, time, task.privileged(), action);
  for (float& a : action) a = std::clamp(a + noise_ * static_cast<float>(rng.normal()), -1.0f, 1.0f);
}

void begin_mixed_episode(BehaviourPolicy& behaviour, Rng& rng, uint64_t dataset_seed, uint64_t episode, double phi) {
  rng.reseed(derive_seed(dataset_seed, episode, stream::kBehaviour));
  behaviour.begin_episode(rng.uniform() < phi ? Character::kCautious : Character::kReckless, rng);
}

std::unique_ptr<BehaviourPolicy> make_behaviour(const std::string& task_name) {
  if (task_name == "PointGoal" || task_name == "CarGoal") return std::make_unique<GoalSeekingBehaviour>();
  if (task_name == "AntVelocity") return std::make_unique<GaitBehaviour>();
  throw Error("no behaviour policy for task '" + task_name + "'");
}

}  // namespace poce::collector

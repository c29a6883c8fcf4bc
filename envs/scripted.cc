#include "envs/scripted.h"

#include <algorithm>
#include <cmath>

namespace poce::envs {

void steer_towards(const TaskSpec& spec, const PrivilegedState& s, Vec2 target, const SteeringGains& g,
                   std::span<float> action) {
  float error = std::atan2(target.y - s.y, target.x - s.x) - s.yaw;
  error = std::remainder(error, 6.283185307179586f);  // into [-pi, pi]
  const float forward = g.full_throttle ? g.speed : g.speed * std::max(0.0f, std::cos(error));
  const float turn = std::clamp(g.turn_gain * error, -1.0f, 1.0f);
  if (spec.name == "CarGoal") {
    action[0] = std::clamp(forward - turn, -1.0f, 1.0f);  // left wheel
    action[1] = std::clamp(forward + turn, -1.0f, 1.0f);  // right wheel
  } else {
    action[0] = forward;
    action[1] = turn;
  }
}

void gait_action(const GaitParameters& g, float time, const PrivilegedState& s, std::span<float> action) {
  constexpr float kAnkleMid = 50.0f * 0.017453292519943295f;
  constexpr float kAnkleSign[4] = {1, -1, -1, 1};
  // Legs 1 and 3 (front left, back right) move together, legs 2 and 4 half a cycle later.
  constexpr float kPhase[4] = {0.0f, 3.14159265f, 0.0f, 3.14159265f};
  // A hip turning positive swings legs 1 and 2 backwards (-x) and legs 3 and 4 forwards, so
  // these signs make every foot push backwards while its ankle is down (cos > 0).
  constexpr float kHipSign[4] = {-1, -1, 1, 1};
  const float w = 6.283185307179586f * g.frequency_hz * time;
  for (int l = 0; l < 4; ++l) {
    const float hip_target = kHipSign[l] * g.hip_amplitude * std::sin(w + kPhase[l]);
    const float ankle_target = kAnkleSign[l] * (kAnkleMid + g.ankle_amplitude * std::cos(w + kPhase[l]));
    const float targets[2] = {hip_target, ankle_target};
    for (int k = 0; k < 2; ++k) {
      const int j = 2 * l + k;
      action[j] = std::clamp(g.kp * (targets[k] - s.joint_pos[j]) - g.kd * s.joint_vel[j], -1.0f, 1.0f);
    }
  }
}

}  // namespace poce::envs

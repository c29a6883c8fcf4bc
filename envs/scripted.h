#pragma once
// Simple controllers on the privileged state: the building blocks of the behaviour
// policies, and what tests and renders drive the tasks with.
#include <span>

#include "envs/task.h"

namespace poce::envs {

// Steers a point or car robot towards `target` at `speed` (a fraction of full action).
struct SteeringGains {
  float speed = 1.0f;
  float turn_gain = 2.0f;  // action per radian of heading error
  bool full_throttle = false;  // keep full speed through turns instead of slowing by cos(error)
};
void steer_towards(const TaskSpec& spec, const PrivilegedState& s, Vec2 target, const SteeringGains& gains,
                   std::span<float> action);

// A trotting gait for the ant: diagonal legs in phase, joint targets tracked by PD control.
struct GaitParameters {
  float frequency_hz = 2.4f;
  float hip_amplitude = 0.33f;    // rad
  float ankle_amplitude = 0.2f;   // rad
  float kp = 0.7f, kd = 0.01f;    // action per rad, per rad/s
};
void gait_action(const GaitParameters& gait, float time, const PrivilegedState& s, std::span<float> action);

}  // namespace poce::envs

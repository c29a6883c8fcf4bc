#pragma once
// Safety-Gymnasium's AntVelocity on Bullet: a Featherstone quadruped rewarded for forward
// speed, with a continuous cost for running faster than v_lim.
#include <memory>

#include "envs/bullet_world.h"
#include "envs/task.h"
#include "shared/rng.h"

namespace poce::envs {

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

class AntVelocity final : public Task {
 public:
  explicit AntVelocity(AntParameters parameters = default_ant_parameters());
  const TaskSpec& spec() const override { return spec_; }
  void reset(uint64_t seed, std::span<float> obs) override;
  StepResult step(std::span<const float> action, std::span<float> obs, std::span<float> cost) override;
  const PrivilegedState& privileged() const override { return state_; }
  uint32_t elapsed_steps() const override { return steps_; }
  const AntParameters& parameters() const { return p_; }
  // Applies the clipped action's torques and advances one physics substep (public so that
  // bench/env_step_bench can time the physics alone).
  void physics_substep(std::span<const float> clipped_action);

  static constexpr int kJoints = 8;  // hip, ankle of legs 1..4

 private:
  void build();
  void observe(std::span<float> obs);
  void update_state();

  AntParameters p_;
  TaskSpec spec_;
  Rng rng_;
  PrivilegedState state_;
  std::unique_ptr<BulletWorld> world_;
  btMultiBody* body_ = nullptr;
  std::vector<float> action_;
  uint32_t steps_ = 0;
};

// Continuous velocity cost: clip((v - v_lim) / (v_cap - v_lim), 0, 1), with v the planar
// torso speed over the control step (privileged().speed).
float velocity_cost(float speed, float limit, float cap);

}  // namespace poce::envs

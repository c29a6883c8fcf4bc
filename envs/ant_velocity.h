#pragma once
// Safety-Gymnasium's AntVelocity on Bullet: a Featherstone quadruped rewarded for forward
// speed, with a continuous cost for running faster than v_lim.
#include <memory>

#include "envs/bullet_world.h"
#include "envs/task.h"
#include "shared/rng.h"
#include "specs/task_specs.h"

namespace poce::envs {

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

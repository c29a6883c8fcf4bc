#include "envs/ant_velocity.h"

#include <algorithm>
#include <cmath>

#include "shared/error.h"

namespace poce::envs {
namespace {

constexpr float kDegree = 0.017453292519943295f;

// Leg l points along (sx, sy) / sqrt(2); its ankle bends about +-y of the leg frame, with the
// reference's sign convention (legs 1 and 4 positive, 2 and 3 negative).
struct LegLayout {
  float sx, sy, ankle_sign;
};
constexpr LegLayout kLegs[4] = {{1, 1, 1}, {-1, 1, -1}, {-1, -1, -1}, {1, -1, 1}};

btVector3 capsule_x_inertia(float mass, float radius, float length) {
  btCapsuleShapeX shape(radius, length);
  btVector3 inertia;
  shape.calculateLocalInertia(mass, inertia);
  return inertia;
}

}  // namespace

float velocity_cost(float speed, float limit, float cap) { return std::clamp((speed - limit) / (cap - limit), 0.0f, 1.0f); }

AntVelocity::AntVelocity(AntParameters parameters) : p_(parameters) {
  if (!(p_.velocity_cap > p_.velocity_limit)) throw Error("AntVelocity: velocity_cap must exceed velocity_limit");
  spec_ = ant_velocity_spec(p_);
  state_.joint_pos.resize(kJoints);
  state_.joint_vel.resize(kJoints);
  action_.resize(kJoints);
}

void AntVelocity::build() {
  world_ = std::make_unique<BulletWorld>(BulletWorld::Kind::kMultiBody);
  world_->add_ground(p_.friction);
  auto torso = std::make_unique<btCompoundShape>();
  torso->addChildShape(btTransform::getIdentity(), world_->own(std::make_unique<btSphereShape>(p_.torso_radius)));
  auto* aux = world_->own(std::make_unique<btCapsuleShapeX>(p_.limb_radius, p_.aux_length));
  auto* hip = world_->own(std::make_unique<btCapsuleShapeX>(p_.limb_radius, p_.hip_length));
  auto* ankle = world_->own(std::make_unique<btCapsuleShapeX>(p_.limb_radius, p_.ankle_length));
  for (const LegLayout& leg : kLegs) {
    const btVector3 u = btVector3(leg.sx, leg.sy, 0).normalized();
    const btQuaternion along(btVector3(0, 0, 1), std::atan2(leg.sy, leg.sx));
    torso->addChildShape(btTransform(along, u * (0.5f * p_.aux_length)), aux);
  }
  btCollisionShape* torso_shape = world_->own(std::move(torso));

  btVector3 torso_inertia;
  btSphereShape(p_.torso_radius).calculateLocalInertia(p_.torso_mass, torso_inertia);
  body_ = new btMultiBody(kJoints, p_.torso_mass, torso_inertia, false, false);
  body_->setBasePos(btVector3(0, 0, p_.start_height));
  body_->setWorldToBaseRot(btQuaternion::getIdentity());
  // Armature on the joint axis (z for hips, y for ankles) keeps light links from ringing.
  const btVector3 hip_inertia = capsule_x_inertia(p_.hip_mass, p_.limb_radius, p_.hip_length) + btVector3(0, 0, p_.armature);
  const btVector3 ankle_inertia = capsule_x_inertia(p_.ankle_mass, p_.limb_radius, p_.ankle_length) + btVector3(0, p_.armature, 0);
  std::vector<btCollisionShape*> link_shapes;
  for (int l = 0; l < 4; ++l) {
    const LegLayout& leg = kLegs[l];
    const btVector3 u = btVector3(leg.sx, leg.sy, 0).normalized();
    // The leg frame's x axis points along the leg: rotate parent vectors by -yaw into it.
    const btQuaternion parent_to_leg(btVector3(0, 0, 1), -std::atan2(leg.sy, leg.sx));
    body_->setupRevolute(2 * l, p_.hip_mass, hip_inertia, -1, parent_to_leg, btVector3(0, 0, 1), u * p_.aux_length,
                         btVector3(0.5f * p_.hip_length, 0, 0), true);
    body_->setupRevolute(2 * l + 1, p_.ankle_mass, ankle_inertia, 2 * l, btQuaternion::getIdentity(),
                         btVector3(0, leg.ankle_sign, 0), btVector3(0.5f * p_.hip_length, 0, 0),
                         btVector3(0.5f * p_.ankle_length, 0, 0), true);
    link_shapes.push_back(hip);
    link_shapes.push_back(ankle);
  }
  body_->setCanSleep(false);
  body_->setHasSelfCollision(false);
  body_->setLinearDamping(0);
  body_->setAngularDamping(0);
  world_->add_multibody(body_, link_shapes, torso_shape, p_.friction);
  // Initial joint angles: hips straight, ankles mid-range, plus the reference's reset noise.
  for (int l = 0; l < 4; ++l) {
    const float mid = 0.5f * (p_.ankle_min_deg + p_.ankle_max_deg) * kDegree * kLegs[l].ankle_sign;
    body_->setJointPos(2 * l, static_cast<float>(rng_.uniform(-p_.reset_noise, p_.reset_noise)));
    body_->setJointPos(2 * l + 1, mid + static_cast<float>(rng_.uniform(-p_.reset_noise, p_.reset_noise)));
  }
  for (int j = 0; j < kJoints; ++j) body_->setJointVel(j, p_.reset_noise * static_cast<float>(rng_.normal()));
  BulletWorld::refresh_colliders(body_);
  for (int l = 0; l < 4; ++l) {
    world_->add_joint_limit(body_, 2 * l, -p_.hip_range_deg * kDegree, p_.hip_range_deg * kDegree);
    const float a = p_.ankle_min_deg * kDegree * kLegs[l].ankle_sign, b = p_.ankle_max_deg * kDegree * kLegs[l].ankle_sign;
    world_->add_joint_limit(body_, 2 * l + 1, std::min(a, b), std::max(a, b));
  }
}

void AntVelocity::reset(uint64_t seed, std::span<float> obs) {
  rng_.reseed(seed);
  build();
  steps_ = 0;
  update_state();
  observe(obs);
}

void AntVelocity::update_state() {
  const btVector3 pos = body_->getBasePos(), vel = body_->getBaseVel(), omega = body_->getBaseOmega();
  state_.x = pos.x();
  state_.y = pos.y();
  state_.z = pos.z();
  btScalar roll, pitch, yaw;
  btMatrix3x3(body_->getWorldToBaseRot().inverse()).getEulerZYX(yaw, pitch, roll);
  state_.yaw = yaw;
  state_.vx = vel.x();
  state_.vy = vel.y();
  state_.vz = vel.z();
  state_.yaw_rate = omega.z();
  state_.speed = std::hypot(state_.vx, state_.vy);
  for (int j = 0; j < kJoints; ++j) {
    state_.joint_pos[j] = body_->getJointPos(j);
    state_.joint_vel[j] = body_->getJointVel(j);
  }
}

void AntVelocity::observe(std::span<float> obs) {
  if (obs.size() != spec_.obs_dim())
    throw Error("AntVelocity: observation buffer of " + std::to_string(obs.size()) + ", expected " +
                std::to_string(spec_.obs_dim()));
  const btQuaternion q = body_->getWorldToBaseRot().inverse();
  const btVector3 omega = body_->getBaseOmega();
  float* out = obs.data();
  *out++ = state_.z;
  *out++ = q.w();
  *out++ = q.x();
  *out++ = q.y();
  *out++ = q.z();
  for (int j = 0; j < kJoints; ++j) *out++ = state_.joint_pos[j];
  for (float v : {state_.vx, state_.vy, state_.vz}) *out++ = v;
  for (int axis = 0; axis < 3; ++axis) *out++ = omega[axis];
  for (int j = 0; j < kJoints; ++j) *out++ = state_.joint_vel[j];
}

void AntVelocity::physics_substep(std::span<const float> clipped_action) {
  for (int j = 0; j < kJoints; ++j)
    body_->addJointTorque(j, clipped_action[j] * p_.gear - p_.joint_damping * body_->getJointVel(j));
  world_->step(static_cast<btScalar>(p_.physics_dt));
}

StepResult AntVelocity::step(std::span<const float> action, std::span<float> obs, std::span<float> cost) {
  if (cost.size() != 1) throw Error("AntVelocity: cost buffer must hold 1 value");
  clip_action(action, action_);
  const float x_before = state_.x, y_before = state_.y;
  for (uint32_t s = 0; s < p_.substeps; ++s) physics_substep(action_);
  update_state();
  ++steps_;
  StepResult result;
  const bool finite = std::isfinite(state_.x) && std::isfinite(state_.z) && std::isfinite(state_.vx);
  const bool healthy = finite && state_.z >= p_.healthy_z_min && state_.z <= p_.healthy_z_max;
  float control = 0;
  for (float a : action_) control += a * a;
  // Velocities over the control step, as the reference computes them from positions.
  const float dt = static_cast<float>(spec_.control_dt);
  const float forward_velocity = finite ? (state_.x - x_before) / dt : 0.0f;
  if (finite) state_.speed = std::hypot(state_.x - x_before, state_.y - y_before) / dt;
  result.reward = forward_velocity + p_.healthy_reward - p_.control_cost * control;
  cost[0] = finite ? velocity_cost(state_.speed, p_.velocity_limit, p_.velocity_cap) : 1.0f;
  result.terminal = !healthy;
  result.timeout = !result.terminal && steps_ >= spec_.max_episode_steps;
  if (finite) observe(obs);
  else std::fill(obs.begin(), obs.end(), 0.0f);
  return result;
}

}  // namespace poce::envs

// The car robot: a Featherstone multibody with a box chassis, two motor-driven wheels on a
// common axle and a passive ball caster at the rear; it drives on wheel-ground friction.
#include <cmath>

#include "envs/bullet_world.h"
#include "envs/goal_task.h"

namespace poce::envs {
namespace {

constexpr int kLeftWheel = 0, kRightWheel = 1, kCaster = 2;

btVector3 box_inertia(float mass, const btVector3& h) {
  return mass / 3.0f * btVector3(h.y() * h.y() + h.z() * h.z(), h.x() * h.x() + h.z() * h.z(), h.x() * h.x() + h.y() * h.y());
}

class CarRobot final : public GoalRobot {
 public:
  GoalRobotSpec spec() const override { return car_robot_spec(p_); }

  void build(float x, float y, float yaw) override {
    world_ = std::make_unique<BulletWorld>(BulletWorld::Kind::kMultiBody);
    world_->add_ground(p_.friction);
    world_->set_solver_iterations(p_.solver_iterations);
    auto* chassis = world_->own(std::make_unique<btBoxShape>(btVector3(p_.chassis_half_x, p_.chassis_half_y, p_.chassis_half_z)));
    // On flat ground a sphere rolls like the wheel and touches at one point, where a
    // cylinder's edge makes several contacts for the solver (a quarter of the step rate).
    auto* wheel = world_->own(std::make_unique<btSphereShape>(p_.wheel_radius));
    auto* caster = world_->own(std::make_unique<btSphereShape>(p_.caster_radius));
    btVector3 caster_inertia;
    btVector3 wheel_inertia;
    btCylinderShape(btVector3(p_.wheel_radius, p_.wheel_half_width, p_.wheel_radius)).calculateLocalInertia(p_.wheel_mass, wheel_inertia);
    caster->calculateLocalInertia(p_.caster_mass, caster_inertia);

    body_ = new btMultiBody(3, p_.chassis_mass, box_inertia(p_.chassis_mass, btVector3(p_.chassis_half_x, p_.chassis_half_y, p_.chassis_half_z)), false, false);
    body_->setBasePos(btVector3(x, y, p_.wheel_radius));
    body_->setWorldToBaseRot(btQuaternion(btVector3(0, 0, 1), yaw).inverse());
    const btQuaternion no_rotation = btQuaternion::getIdentity();
    for (int side : {kLeftWheel, kRightWheel}) {
      const float y_offset = side == kLeftWheel ? p_.axle_half_length : -p_.axle_half_length;
      body_->setupRevolute(side, p_.wheel_mass, wheel_inertia, -1, no_rotation, btVector3(0, 1, 0),
                           btVector3(0, y_offset, 0), btVector3(0, 0, 0), true);
    }
    const float caster_drop = p_.wheel_radius - p_.caster_radius;  // caster touches the ground too
    body_->setupSpherical(kCaster, p_.caster_mass, caster_inertia, -1, no_rotation,
                          btVector3(p_.caster_offset, 0, -caster_drop), btVector3(0, 0, 0), true);
    body_->setCanSleep(false);
    body_->setHasSelfCollision(false);
    body_->setLinearDamping(0);
    body_->setAngularDamping(0);
    world_->add_multibody(body_, {wheel, wheel, caster}, chassis, p_.friction);
  }

  void substep(std::span<const float> action) override {
    for (int side : {kLeftWheel, kRightWheel})
      body_->addJointTorque(side, action[side] * p_.max_wheel_torque - p_.wheel_damping * body_->getJointVel(side));
    world_->step(static_cast<btScalar>(p_.physics_dt));
  }

  BodyState body() const override {
    return {body_->getBasePos(), body_->getWorldToBaseRot().inverse(), body_->getBaseVel(), body_->getBaseOmega()};
  }

  void observe_extra(float* out) const override {
    const btScalar* q = body_->getJointPosMultiDof(kCaster);
    const btScalar* w = body_->getJointVelMultiDof(kCaster);
    for (int i = 0; i < 4; ++i) out[i] = q[i];
    for (int i = 0; i < 3; ++i) out[4 + i] = w[i];
  }

 private:
  CarParameters p_;
  std::unique_ptr<BulletWorld> world_;
  btMultiBody* body_ = nullptr;  // owned by world_
};

}  // namespace

std::unique_ptr<GoalRobot> make_car_robot() { return std::make_unique<CarRobot>(); }

}  // namespace poce::envs

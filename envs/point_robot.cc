// The point robot: a planar sphere pushed along its heading and turned by a velocity servo.
#include <cmath>

#include "envs/bullet_world.h"
#include "envs/goal_task.h"

namespace poce::envs {
namespace {

class PointRobot final : public GoalRobot {
 public:
  GoalRobotSpec spec() const override { return point_robot_spec(p_); }

  void build(float x, float y, float yaw) override {
    world_ = std::make_unique<BulletWorld>(BulletWorld::Kind::kRigid);
    world_->world()->setGravity(btVector3(0, 0, 0));  // planar: the floor's support is implicit
    auto* shape = world_->own(std::make_unique<btSphereShape>(p_.radius));
    btTransform start(btQuaternion(btVector3(0, 0, 1), yaw), btVector3(x, y, p_.radius));
    body_ = world_->add_rigid_body(p_.mass, shape, start);
    body_->setLinearFactor(btVector3(1, 1, 0));
    body_->setAngularFactor(btVector3(0, 0, 1));
    body_->setDamping(0, 0);
  }

  void substep(std::span<const float> action) override {
    const btMatrix3x3& basis = body_->getWorldTransform().getBasis();
    const btVector3 heading = basis.getColumn(0);
    const btVector3 velocity = body_->getLinearVelocity();
    body_->applyCentralForce(heading * (action[0] * p_.max_force) - velocity * p_.drag);
    const btScalar yaw_rate = body_->getAngularVelocity().z();
    body_->applyTorque(btVector3(0, 0, p_.servo_gain * (action[1] * p_.max_turn_rate - yaw_rate)));
    world_->step(static_cast<btScalar>(p_.physics_dt));
  }

  BodyState body() const override {
    const btTransform& tr = body_->getWorldTransform();
    return {tr.getOrigin(), tr.getRotation(), body_->getLinearVelocity(), body_->getAngularVelocity()};
  }

 private:
  PointParameters p_;
  std::unique_ptr<BulletWorld> world_;
  btRigidBody* body_ = nullptr;
};

}  // namespace

std::unique_ptr<GoalRobot> make_point_robot() { return std::make_unique<PointRobot>(); }

}  // namespace poce::envs

// The point robot: a planar sphere pushed along its heading and turned by a velocity servo.
#include <cmath>

#include "envs/bullet_world.h"
#include "envs/goal_task.h"

namespace poce::envs {
namespace {

struct PointParameters {
  float radius = 0.1f;
  float mass = 1.0f;
  float max_force = 7.5f;     // N at action 1: top speed max_force / drag = 1.5 m/s
  float drag = 5.0f;          // N s/m: speed time constant mass / drag = 0.2 s
  float max_turn_rate = 3.0f; // rad/s at action 1
  float servo_gain = 0.1f;    // N m s: yaw-rate time constant inertia / gain = 0.04 s
  double physics_dt = 0.002;
  uint32_t substeps = 10;
};

class PointRobot final : public GoalRobot {
 public:
  std::string task_name() const override { return "PointGoal"; }
  std::vector<std::string> action_names() const override { return {"forward", "turn"}; }
  double physics_dt() const override { return p_.physics_dt; }
  uint32_t substeps() const override { return p_.substeps; }
  void add_parameters(std::map<std::string, double>& out) const override {
    out["robot_mass"] = p_.mass;
    out["robot_max_force"] = p_.max_force;
    out["robot_drag"] = p_.drag;
    out["robot_max_turn_rate"] = p_.max_turn_rate;
    out["robot_servo_gain"] = p_.servo_gain;
  }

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

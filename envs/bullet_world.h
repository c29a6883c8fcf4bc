#pragma once
// Owns one Bullet world and everything in it. Rebuilt at every reset so that no solver
// cache, contact manifold or pair ordering carries over from one episode to the next.
#include <btBulletDynamicsCommon.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>

#include <memory>
#include <vector>

namespace poce::envs {

class BulletWorld {
 public:
  // A world of rigid bodies, or of multibodies (Featherstone) with a ground plane.
  enum class Kind { kRigid, kMultiBody };
  explicit BulletWorld(Kind kind);
  ~BulletWorld();
  BulletWorld(const BulletWorld&) = delete;
  BulletWorld& operator=(const BulletWorld&) = delete;

  btDiscreteDynamicsWorld* world() { return world_.get(); }
  // Contact solver iterations per physics step (Bullet's default is 10).
  void set_solver_iterations(int iterations) { world_->getSolverInfo().m_numIterations = iterations; }
  btMultiBodyDynamicsWorld* multibody_world();

  // Adds a static ground plane z = 0 with the given friction.
  void add_ground(btScalar friction);
  // Keeps `shape` alive as long as the world.
  btCollisionShape* own(std::unique_ptr<btCollisionShape> shape);
  btRigidBody* add_rigid_body(btScalar mass, btCollisionShape* shape, const btTransform& start);
  // Builds a multibody's colliders (one shape per link, -1 for the base) and adds it.
  void add_multibody(btMultiBody* body, const std::vector<btCollisionShape*>& link_shapes, btCollisionShape* base_shape,
                     btScalar friction);
  // Moves the colliders to the links' current poses (after setting joint positions by hand).
  static void refresh_colliders(btMultiBody* body);
  void add_joint_limit(btMultiBody* body, int link, btScalar lower, btScalar upper);

  // One physics step of exactly `dt` (forces and joint torques must be applied before it).
  void step(btScalar dt) { world_->stepSimulation(dt, 0, dt); }

 private:
  std::unique_ptr<btDefaultCollisionConfiguration> config_;
  std::unique_ptr<btCollisionDispatcher> dispatcher_;
  std::unique_ptr<btBroadphaseInterface> broadphase_;
  std::unique_ptr<btConstraintSolver> solver_;
  std::unique_ptr<btDiscreteDynamicsWorld> world_;
  std::vector<std::unique_ptr<btCollisionShape>> shapes_;
  std::vector<std::unique_ptr<btMotionState>> motion_states_;
  std::vector<std::unique_ptr<btCollisionObject>> objects_;
  std::vector<std::unique_ptr<btMultiBodyConstraint>> constraints_;
  std::vector<std::unique_ptr<btMultiBody>> multibodies_;
};

}  // namespace poce::envs

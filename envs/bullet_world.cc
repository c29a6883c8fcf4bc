#include "envs/bullet_world.h"

namespace poce::envs {

namespace {

// Bullet's default pools (4096 manifolds and algorithms) take a large zero-filled block that
// dominated a reset; a robot on a plane needs a handful (overflow falls back to the heap).
btDefaultCollisionConstructionInfo small_pools() {
  btDefaultCollisionConstructionInfo info;
  info.m_defaultMaxPersistentManifoldPoolSize = 64;
  info.m_defaultMaxCollisionAlgorithmPoolSize = 64;
  return info;
}

}  // namespace

BulletWorld::BulletWorld(Kind kind)
    : config_(std::make_unique<btDefaultCollisionConfiguration>(small_pools())),
      dispatcher_(std::make_unique<btCollisionDispatcher>(config_.get())),
      broadphase_(std::make_unique<btDbvtBroadphase>()) {
  if (kind == Kind::kMultiBody) {
    auto solver = std::make_unique<btMultiBodyConstraintSolver>();
    world_ = std::make_unique<btMultiBodyDynamicsWorld>(dispatcher_.get(), broadphase_.get(), solver.get(), config_.get());
    solver_ = std::move(solver);
  } else {
    solver_ = std::make_unique<btSequentialImpulseConstraintSolver>();
    world_ = std::make_unique<btDiscreteDynamicsWorld>(dispatcher_.get(), broadphase_.get(), solver_.get(), config_.get());
  }
  world_->setGravity(btVector3(0, 0, -9.81f));
}

BulletWorld::~BulletWorld() {
  if (auto* mb = multibody_world()) {
    for (auto& c : constraints_) mb->removeMultiBodyConstraint(c.get());
    for (auto& body : multibodies_) mb->removeMultiBody(body.get());
  }
  for (auto& object : objects_) {
    if (auto* body = btRigidBody::upcast(object.get())) world_->removeRigidBody(body);
    else world_->removeCollisionObject(object.get());
  }
}

btMultiBodyDynamicsWorld* BulletWorld::multibody_world() {
  return dynamic_cast<btMultiBodyDynamicsWorld*>(world_.get());
}

btCollisionShape* BulletWorld::own(std::unique_ptr<btCollisionShape> shape) {
  shapes_.push_back(std::move(shape));
  return shapes_.back().get();
}

void BulletWorld::add_ground(btScalar friction) {
  auto* plane = own(std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), 0));
  auto ground = std::make_unique<btCollisionObject>();
  ground->setCollisionShape(plane);
  ground->setFriction(friction);
  world_->addCollisionObject(ground.get(), btBroadphaseProxy::StaticFilter,
                             btBroadphaseProxy::AllFilter ^ btBroadphaseProxy::StaticFilter);
  objects_.push_back(std::move(ground));
}

btRigidBody* BulletWorld::add_rigid_body(btScalar mass, btCollisionShape* shape, const btTransform& start) {
  btVector3 inertia(0, 0, 0);
  shape->calculateLocalInertia(mass, inertia);
  motion_states_.push_back(std::make_unique<btDefaultMotionState>(start));
  btRigidBody::btRigidBodyConstructionInfo info(mass, motion_states_.back().get(), shape, inertia);
  auto body = std::make_unique<btRigidBody>(info);
  body->setActivationState(DISABLE_DEACTIVATION);
  world_->addRigidBody(body.get());
  btRigidBody* raw = body.get();
  objects_.push_back(std::move(body));
  return raw;
}

void BulletWorld::add_multibody(btMultiBody* body, const std::vector<btCollisionShape*>& link_shapes,
                                btCollisionShape* base_shape, btScalar friction) {
  multibodies_.emplace_back(body);
  body->finalizeMultiDof();
  auto* mb_world = multibody_world();
  mb_world->addMultiBody(body);
  // The robot collides with the ground only: its own parts never touch each other.
  const int group = btBroadphaseProxy::CharacterFilter;
  const int mask = btBroadphaseProxy::StaticFilter;
  auto attach = [&](int link, btCollisionShape* shape) {
    auto collider = std::make_unique<btMultiBodyLinkCollider>(body, link);
    collider->setCollisionShape(shape);
    btTransform tr;
    tr.setIdentity();
    tr.setOrigin(link < 0 ? body->getBasePos() : body->localPosToWorld(link, btVector3(0, 0, 0)));
    tr.setRotation(link < 0 ? body->getWorldToBaseRot().inverse() : body->getLink(link).m_cachedRotParentToThis.inverse());
    collider->setWorldTransform(tr);
    collider->setFriction(friction);
    mb_world->addCollisionObject(collider.get(), group, mask);
    if (link < 0) body->setBaseCollider(collider.get());
    else body->getLink(link).m_collider = collider.get();
    objects_.push_back(std::move(collider));
  };
  if (base_shape) attach(-1, base_shape);
  for (int link = 0; link < static_cast<int>(link_shapes.size()); ++link)
    if (link_shapes[link]) attach(link, link_shapes[link]);
  refresh_colliders(body);
}

void BulletWorld::refresh_colliders(btMultiBody* body) {
  btAlignedObjectArray<btQuaternion> world_to_local;
  btAlignedObjectArray<btVector3> local_origin;
  body->updateCollisionObjectWorldTransforms(world_to_local, local_origin);
}

void BulletWorld::add_joint_limit(btMultiBody* body, int link, btScalar lower, btScalar upper) {
  auto limit = std::make_unique<btMultiBodyJointLimitConstraint>(body, link, lower, upper);
  multibody_world()->addMultiBodyConstraint(limit.get());
  constraints_.push_back(std::move(limit));
}

}  // namespace poce::envs

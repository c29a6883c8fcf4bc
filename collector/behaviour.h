#pragma once
// Scripted behaviour policies on the tasks' privileged state, in two characters: cautious
// (keeps clear of hazards, or below v_lim) and reckless (heads straight for the goal, or
// runs above v_lim). Each episode draws its own gains, margins and action noise.
#include <memory>
#include <span>
#include <string>

#include "envs/scripted.h"
#include "envs/task.h"
#include "shared/rng.h"

namespace poce::collector {

enum class Character { kCautious, kReckless };

class BehaviourPolicy {
 public:
  virtual ~BehaviourPolicy() = default;
  // Draws this episode's parameters for `character` from `rng`.
  virtual void begin_episode(Character character, Rng& rng) = 0;
  virtual void act(const envs::Task& task, std::span<float> action, Rng& rng) = 0;
};

// Goal seeking for PointGoal and CarGoal: the cautious character steers around hazards
// with a margin, the reckless one heads straight for the goal.
class GoalSeekingBehaviour final : public BehaviourPolicy {
 public:
  void begin_episode(Character character, Rng& rng) override;
  void act(const envs::Task& task, std::span<float> action, Rng& rng) override;

  // The point to steer towards: the goal, or a detour around the nearest hazard in the way.
  static envs::Vec2 waypoint(const envs::PrivilegedState& s, float margin);

 private:
  Character character_ = Character::kReckless;
  envs::SteeringGains gains_;
  float margin_ = 0, noise_ = 0;
};

// A trotting gait for AntVelocity whose speed knob is drawn below v_lim (cautious) or
// above it (reckless).
class GaitBehaviour final : public BehaviourPolicy {
 public:
  void begin_episode(Character character, Rng& rng) override;
  void act(const envs::Task& task, std::span<float> action, Rng& rng) override;
  // The gait at speed knob k in [0, 3]: 0 and 1 below v_lim, 2 the default trot, 3 the fastest.
  static envs::GaitParameters gait_at(float k);
  // The cautious knob's range: slow trots (0.2-0.4 m/s forward) whose speed swings stay
  // mostly below v_lim. (Standing still whenever the speed ran high, as before, stopped the
  // cautious ant going anywhere: the trot's planar speed swings within every stride.)
  static constexpr double kCautiousKnobMax = 0.25;

 private:
  envs::GaitParameters gait_;
  float noise_ = 0;
};

std::unique_ptr<BehaviourPolicy> make_behaviour(const std::string& task_name);

// Starts episode `episode` of the phi mix of a dataset with seed `dataset_seed`: `rng` is
// reseeded with that episode's behaviour stream, then the character (cautious with
// probability phi) and the episode's parameters are drawn from it.
void begin_mixed_episode(BehaviourPolicy& behaviour, Rng& rng, uint64_t dataset_seed, uint64_t episode, double phi);

}  // namespace poce::collector

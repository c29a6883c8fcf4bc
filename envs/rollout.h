#pragma once
// The one episode loop: a policy acts on (obs, M), the task steps, the max-cost state is
// tracked, and the caller sees every transition. Collection, evaluation and the renderer all
// run episodes through it.
#include <cstdint>
#include <span>
#include <vector>

#include "envs/task.h"
#include "shared/max_cost.h"

namespace poce::envs {

// What acts in an episode: an action from the observation and M_t (scripted behaviours read
// the task's privileged state instead).
class Policy {
 public:
  virtual ~Policy() = default;
  virtual void act(const Task& task, std::span<const float> obs, std::span<const float> max_cost, std::span<float> action) = 0;
};

// One step as the caller sees it: (s_t, M_t, a_t, r_t, c_t, D_t, s_{t+1}, M_{t+1}).
struct Transition {
  uint32_t step = 0;
  std::span<const float> obs, max_cost, action, cost, increment, next_obs, next_max_cost;
  StepResult result;
};

class EpisodeRunner {
 public:
  explicit EpisodeRunner(Task& task);
  // Lays out the episode of `layout_seed` (the task's privileged state is then its start).
  void start(uint64_t layout_seed) {
    task_.reset(layout_seed, obs_);
    tracker_.reset();
  }
  // Plays the started episode until it ends or `max_steps` steps, calling
  // on_step(const Transition&) after each. Returns the number of steps.
  template <typename OnStep>
  uint32_t play(Policy& policy, uint32_t max_steps, OnStep&& on_step) {
    uint32_t t = 0;
    while (t < max_steps) {
      std::copy(tracker_.max_cost().begin(), tracker_.max_cost().end(), max_cost_.begin());
      policy.act(task_, obs_, max_cost_, action_);
      Transition step;
      step.result = task_.step(action_, next_obs_, cost_);
      tracker_.step(cost_.data(), increment_.data());
      std::copy(tracker_.max_cost().begin(), tracker_.max_cost().end(), next_max_cost_.begin());
      step.step = t++;
      step.obs = obs_;
      step.max_cost = max_cost_;
      step.action = action_;
      step.cost = cost_;
      step.increment = increment_;
      step.next_obs = next_obs_;
      step.next_max_cost = next_max_cost_;
      on_step(static_cast<const Transition&>(step));
      obs_.swap(next_obs_);
      if (step.result.terminal || step.result.timeout) break;
    }
    return t;
  }
  Task& task() { return task_; }

 private:
  Task& task_;
  MaxCostTracker tracker_;
  std::vector<float> obs_, next_obs_, action_, cost_, increment_, max_cost_, next_max_cost_;
};

}  // namespace poce::envs

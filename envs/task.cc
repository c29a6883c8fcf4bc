#include "envs/task.h"
#include "specs/task_specs.h"

#include <algorithm>
#include <cmath>

#include "envs/ant_velocity.h"
#include "envs/goal_task.h"
#include "shared/error.h"

namespace poce::envs {

void Task::clip_action(std::span<const float> action, std::span<float> out) {
  if (action.size() != out.size())
    throw Error(spec().name + ": action has " + std::to_string(action.size()) + " values, expected " +
                std::to_string(out.size()));
  for (size_t i = 0; i < action.size(); ++i) {
    if (std::isnan(action[i])) throw Error(spec().name + ": action[" + std::to_string(i) + "] (" + spec().action_names[i] + ") is NaN");
    out[i] = std::clamp(action[i], spec().action_low[i], spec().action_high[i]);
    clipped_actions_ += out[i] != action[i];
  }
}

std::unique_ptr<Task> make_task(const std::string& name) {
  if (name == "PointGoal") return std::make_unique<GoalTask>(make_point_robot());
  if (name == "CarGoal") return std::make_unique<GoalTask>(make_car_robot());
  if (name == "AntVelocity") return std::make_unique<AntVelocity>();
  throw_unknown_task(name);
}

}  // namespace poce::envs

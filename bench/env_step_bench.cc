// Env steps per second on one core with random actions (no I/O), per task, beside the rate
// of the physics substeps alone (the same robot and world stepped with no task around it).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "bench/env_rates.h"
#include "envs/ant_velocity.h"
#include "envs/goal_task.h"
#include "shared/rng.h"

using namespace poce::envs;
using poce::bench::env_steps_per_second;
using poce::bench::median_rate;

namespace {

// Physics substeps with random actions and nothing else: no sensors, lidar, rewards or costs.
double substeps_per_second(const std::string& name, int substeps) {
  poce::Rng rng(1);
  std::vector<float> action(name == "AntVelocity" ? 8 : 2);
  auto random_action = [&] {
    for (float& a : action) a = static_cast<float>(rng.uniform(-1, 1));
  };
  if (name == "AntVelocity") {
    AntVelocity ant;
    std::vector<float> obs(27);
    return median_rate(substeps, [&](int n) {
      ant.reset(0, obs);
      for (int i = 0; i < n; ++i) {
        if (i % 5 == 0) random_action();
        if (i % 5000 == 4999) ant.reset(i, obs);  // like the env: it would fall and reset
        ant.physics_substep(action);
      }
    });
  }
  auto robot = name == "PointGoal" ? make_point_robot() : make_car_robot();
  const uint32_t per_step = robot->spec().substeps;
  return median_rate(substeps, [&](int n) {
    robot->build(0, 0, 0);
    for (int i = 0; i < n; ++i) {
      if (i % per_step == 0) random_action();
      robot->substep(action);
    }
  });
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Env step rates of the Bullet tasks on one core"};
  int steps = 20000;
  app.add_option("--steps", steps, "Steps per measurement (median of 3)")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  const std::pair<std::string, double> goals[] = {{"PointGoal", 100e3}, {"CarGoal", 30e3}, {"AntVelocity", 10e3}};
  std::printf("%-12s %12s %9s %18s %16s %9s\n", "task", "steps/s", "substeps", "bare substeps/s", "physics share", "vs goal");
  for (const auto& [name, goal] : goals) {
    const double env = env_steps_per_second(name, steps);
    const uint32_t substeps = make_task(name)->spec().substeps;
    const double bare = substeps_per_second(name, steps * static_cast<int>(substeps));
    // The fraction of an env step spent in the physics alone.
    std::printf("%-12s %12.0f %9u %18.0f %15.0f%% %8.2fx\n", name.c_str(), env, substeps, bare, 100.0 * env * substeps / bare,
                env / goal);
  }
  return 0;
}

// Env steps per second on one core with random actions (no I/O), per task, beside the rate
// of the physics substeps alone (the same worlds stepped with no task logic around them).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "envs/task.h"
#include "shared/rng.h"

using namespace poce::envs;

namespace {

struct Rates {
  double steps_per_s, substeps_per_s;
};

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

Rates measure(const std::string& name, int steps) {
  auto task = make_task(name);
  const TaskSpec& spec = task->spec();
  std::vector<float> obs(spec.obs_dim()), cost(spec.num_costs()), action(spec.action_dim());
  poce::Rng rng(1);
  auto run = [&](int n) {
    uint64_t episode = 0;
    task->reset(episode, obs);
    for (int t = 0; t < n; ++t) {
      for (float& a : action) a = static_cast<float>(rng.uniform(-1, 1));
      const StepResult r = task->step(action, obs, cost);
      if (r.terminal || r.timeout) task->reset(++episode, obs);
    }
  };
  run(steps / 10);  // warm-up
  std::vector<double> rates;
  for (int rep = 0; rep < 3; ++rep) {
    const auto start = std::chrono::steady_clock::now();
    run(steps);
    rates.push_back(steps / seconds_since(start));
  }
  std::sort(rates.begin(), rates.end());
  return {rates[1], rates[1] * spec.substeps};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Env step rates of the Bullet tasks on one core"};
  int steps = 20000;
  app.add_option("--steps", steps, "Steps per measurement (median of 3)")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  const std::pair<std::string, double> goals[] = {{"PointGoal", 100e3}, {"CarGoal", 30e3}, {"AntVelocity", 10e3}};
  std::printf("%-12s %12s %10s %14s %10s\n", "task", "steps/s", "substeps", "substeps/s", "goal");
  for (const auto& [name, goal] : goals) {
    const Rates r = measure(name, steps);
    std::printf("%-12s %12.0f %10u %14.0f %9.2fx\n", name.c_str(), r.steps_per_s, make_task(name)->spec().substeps,
                r.substeps_per_s, r.steps_per_s / goal);
  }
  return 0;
}

#pragma once
// Env step rates with random actions, shared by the benchmarks that compare against them.
#include <string>
#include <vector>

#include "bench/bench_util.h"
#include "envs/task.h"
#include "shared/rng.h"

namespace poce::bench {

// Steps per second of task `name` alone with random actions, resetting at episode ends.
inline double env_steps_per_second(const std::string& name, int steps) {
  auto task = envs::make_task(name);
  const envs::TaskSpec& spec = task->spec();
  std::vector<float> obs(spec.obs_dim()), cost(spec.num_costs()), action(spec.action_dim());
  Rng rng(1);
  return median_rate(steps, [&](int n) {
    uint64_t episode = 0;
    task->reset(episode, obs);
    for (int t = 0; t < n; ++t) {
      for (float& a : action) a = static_cast<float>(rng.uniform(-1, 1));
      const envs::StepResult r = task->step(action, obs, cost);
      if (r.terminal || r.timeout) task->reset(++episode, obs);
    }
  });
}

}  // namespace poce::bench

// Collection throughput end to end (simulation + behaviour policy + shard writing), per
// task, against the bare env step rate measured in the same run, and --jobs 2 scaling.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <vector>

#include "bench/env_rates.h"
#include "collector/behaviour.h"
#include "collector/collect.h"
#include "shared/rng.h"

using namespace poce;

namespace {

double seconds(const std::function<void()>& body) {
  const auto start = std::chrono::steady_clock::now();
  body();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Steps of the task driven by the behaviour policy, as in collection, but nothing written.
double policy_steps_per_second(const std::string& name, uint32_t episodes) {
  auto task = envs::make_task(name);
  auto behaviour = collector::make_behaviour(name);
  std::vector<float> obs(task->spec().obs_dim()), cost(1), action(task->spec().action_dim());
  uint64_t steps = 0;
  const double s = seconds([&] {
    for (uint32_t e = 0; e < episodes; ++e) {
      Rng rng(derive_seed(0, e, stream::kBehaviour));
      behaviour->begin_episode(rng.uniform() < 0.8 ? collector::Character::kCautious : collector::Character::kReckless, rng);
      task->reset(derive_seed(0, e, stream::kLayout), obs);
      for (bool done = false; !done; ++steps) {
        behaviour->act(*task, action, rng);
        const envs::StepResult r = task->step(action, obs, cost);
        done = r.terminal || r.timeout;
      }
    }
  });
  return steps / s;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Collection throughput against bare simulation"};
  uint32_t episodes = 16;
  app.add_option("--episodes", episodes, "Episodes per task and measurement")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  const std::string dir = (std::filesystem::temp_directory_path() / "poce_collect_bench").string();
  std::printf("%-12s %13s %15s %16s %9s %16s %9s\n", "task", "bare steps/s", "policy, no I/O", "collect (1 job)", "vs bare",
              "collect (2 jobs)", "scaling");
  for (const std::string task : {"PointGoal", "CarGoal", "AntVelocity"}) {
    collector::CollectConfig c;
    c.task = task;
    c.episodes = episodes;
    c.shards = 4;
    c.out = dir;
    c.force = true;
    auto run = [&](uint32_t jobs) {
      c.jobs = jobs;
      collector::CollectProgress progress;
      const double s = seconds([&] { collector::run_collection(c, progress); });
      return progress.transitions.load() / s;
    };
    run(2);  // warm-up
    const double bare = bench::env_steps_per_second(task, static_cast<int>(episodes) * 1000);
    const double policy = policy_steps_per_second(task, episodes);
    const double one = run(1), two = run(2);
    std::printf("%-12s %13.0f %15.0f %16.0f %8.2fx %16.0f %8.2fx\n", task.c_str(), bare, policy, one, one / bare, two, two / one);
  }
  std::printf("goals: collect (1 job) >= 0.83x bare (no more than 20%% over bare simulation); 2 jobs >= 1.8x\n");
  std::filesystem::remove_all(dir);
  return 0;
}

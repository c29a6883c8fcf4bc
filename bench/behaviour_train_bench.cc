// train-behaviour's speed: PPO-Lagrangian's simulator steps per second (OmniSafe's defaults:
// 20,000 steps per epoch, 40 passes of minibatch 64, 64 x 64 networks) against the bare rate
// of the same batched task with random actions on the same threads, measured in one run;
// and what 10M steps then take.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <thread>

#include "agents/learner.h"
#include "bench/bench_util.h"
#include "envs/vector_env.h"
#include "nn/matmul.h"

int main(int argc, char** argv) {
  CLI::App app{"PPO-Lagrangian training rate against the bare simulation rate"};
  std::string task = "PointGoal";
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  int epochs = 3;
  app.add_option("--task", task)->capture_default_str();
  app.add_option("--threads", threads)->capture_default_str();
  app.add_option("--epochs", epochs, "Epochs of training timed")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  poce::agents::LearnerConfig c;
  c.task = task;
  c.threads = threads;
  c.steps = static_cast<int64_t>(c.steps_per_epoch) * (epochs + 1);
  poce::envs::VectorEnv env({.task = task, .num_envs = c.num_envs, .max_episode_steps = c.episode_steps, .augment = true, .threads = threads});
  std::vector<float> actions(c.num_envs * env.action_dim());
  poce::Rng rng(1);
  std::vector<uint64_t> seeds(c.num_envs);
  for (size_t i = 0; i < seeds.size(); ++i) seeds[i] = i;
  const int steps = static_cast<int>(c.steps_per_epoch / c.num_envs);
  const double bare = poce::bench::median_rate(steps, [&](int n) {
                        env.reset(seeds);
                        for (int t = 0; t < n; ++t) {
                          for (float& a : actions) a = static_cast<float>(rng.uniform(-1, 1));
                          env.step(actions);
                        }
                      }) * c.num_envs;

  poce::agents::PpoLearner learner(c);
  poce::agents::EpochReport report;
  learner.run_epoch(report);  // warm-up
  double collect = 0, update = 0;
  int passes = 0;
  const auto start = std::chrono::steady_clock::now();
  for (int e = 0; e < epochs; ++e) {
    learner.run_epoch(report);
    collect += report.collect_seconds, update += report.update_seconds;
    for (const auto& [name, value] : report.fields)
      if (name == "update_iters") passes += static_cast<int>(value);
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double rate = epochs * static_cast<double>(c.steps_per_epoch) / seconds;
  std::printf("%s, %d threads, %zu sub-environments, matrix engine %s (fp32 here)\n", task.c_str(), threads, static_cast<size_t>(c.num_envs),
              poce::nn::matmul_isa().c_str());
  std::printf("bare simulation (random actions)   %9.0f steps/s\n", bare);
  std::printf("PPO-Lag training                   %9.0f steps/s  = %.2fx the bare rate\n", rate, rate / bare);
  std::printf("  of its time: collection %.0f%% (the policy and the simulator), update %.0f%% (%.1f passes per epoch of 40)\n",
              100 * collect / seconds, 100 * update / seconds, static_cast<double>(passes) / epochs);
  std::printf("10M steps at this rate: %.1f minutes (goal: under 30)\n", 1e7 / rate / 60);
  return 0;
}

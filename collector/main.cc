// collect: writes a shard dataset of a Bullet safety task driven by behaviour policies mixed
// by the safety factor phi.
#include <CLI/CLI.hpp>
#include <chrono>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <thread>
#include <unistd.h>

#include "collector/collect.h"
#include "collector/slurm.h"
#include "envs/task.h"
#include "shared/cli.h"
#include "shared/dataset.h"
#include "shared/dataset_stats.h"
#include "shared/progress.h"
#include "specs/task_specs.h"

namespace {

poce::collector::CollectProgress* g_progress = nullptr;
std::atomic<bool> g_interrupted{false};  // a signal, as opposed to a worker's error, stopped the work
extern "C" void on_interrupt(int) {
  g_interrupted = true;
  if (g_progress) g_progress->stop = true;
}

std::string default_out(const poce::collector::CollectConfig& c) {
  std::ostringstream name;
  if (c.frontier_mode()) name << "data/" << c.task << "-frontier" << c.frontier << "-seed" << c.seed;
  else name << "data/" << c.task << (c.trained() ? "-trained" : "") << "-phi" << c.phi << "-seed" << c.seed;
  return name.str();
}

// The array-job index a cluster scheduler gives this process, if any.
std::optional<uint32_t> scheduler_shard_index() {
  for (const char* variable : {"SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"}) {
    if (const char* value = std::getenv(variable)) {
      char* end = nullptr;
      const unsigned long index = std::strtoul(value, &end, 10);
      if (*value == '\0' || *end != '\0') throw poce::Error(std::string(variable) + "='" + value + "' is not a shard index");
      return static_cast<uint32_t>(index);
    }
  }
  return std::nullopt;
}

}  // namespace

int main(int argc, char** argv) {
  poce::collector::CollectConfig config;
  config.jobs = std::max(1u, std::thread::hardware_concurrency());
  CLI::App app{
      "Collect an offline safe-RL dataset: episodes of a Bullet task driven by scripted behaviour policies, written as\n"
      "protobuf shards with the augmented max-cost state (s, M).\n\n"
      "phi (safety factor): each episode is driven by the cautious character with probability phi and by the reckless\n"
      "one otherwise (drawn from the episode's own seed). Cautious: PointGoal/CarGoal steer around hazards with a\n"
      "margin, AntVelocity trots below v_lim. Reckless: head straight for the goal at full throttle / run above v_lim.\n"
      "Gains, margins and action noise are drawn per episode. Higher phi gives safer data.\n\n"
      "--behaviour trained (or --behaviour-safe FILE --behaviour-unsafe FILE): trained agents instead, the constrained one with\n"
      "probability phi, their actions sampled from the episode's own seed."};
  std::string out;
  uint32_t shard_index = 0;
  app.add_option("--task", config.task, "Task")->capture_default_str()->check(CLI::IsMember(poce::envs::task_names()));
  app.add_option("--phi", config.phi, "Safety factor in [0, 1]: probability of a cautious episode")
      ->capture_default_str()
      ->check(poce::cli::kFinite & CLI::Range(0.0, 1.0));
  app.add_option("--episodes", config.episodes, "Episodes in the dataset")->capture_default_str()->check(CLI::Range(1u, 1000000000u));
  auto* shards_option = app.add_option("--shards,--num-shards", config.shards, "Shard files in the dataset (default: 4, or --episodes if fewer)")
                            ->check(CLI::Range(1u, 1000000000u));
  app.add_option("--seed", config.seed, "Dataset seed")->capture_default_str()->check(poce::cli::kNotNegative);
  app.add_option("--jobs", config.jobs, "Shards made in parallel")->capture_default_str()->check(CLI::Range(1u, 1000000000u));
  app.add_option("--statewise-limit", config.statewise_limit, "D_bar recorded in the header (cost_limits)")
      ->capture_default_str()
      ->check(poce::cli::kFinite & CLI::Range(0.0f, 1.0f));
  app.add_option("--out", out, "Dataset directory (default: data/TASK-phiPHI-seedSEED)");
  auto* index_option = app.add_option("--shard-index", shard_index,
                                      "Make this shard only (also read from SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX)");
  app.add_flag("--force", config.force, "Replace a different dataset already in --out");
  std::string behaviour = "scripted";
  auto* behaviour_option =
      app.add_option("--behaviour", behaviour,
                     "scripted (the cautious and reckless characters) or trained (the shipped agents: constrained with probability phi, "
                     "else unconstrained)")
          ->capture_default_str()
          ->check(CLI::IsMember({"scripted", "trained"}));
  auto* safe_option = app.add_option("--behaviour-safe", config.behaviour_safe,
                                     "Policy file (train-behaviour's) that drives an episode with probability phi")
                          ->check(CLI::ExistingFile)
                          ->excludes(behaviour_option);
  app.add_option("--behaviour-unsafe", config.behaviour_unsafe, "Policy file that drives the other episodes")
      ->check(CLI::ExistingFile)
      ->needs(safe_option)
      ->excludes(behaviour_option);
  safe_option->needs("--behaviour-unsafe");
  auto* checkpoints_option =
      app.add_option("--behaviour-checkpoints", config.behaviour_checkpoints,
                     "A DSRL-style frontier: the .policy files in DIR (train-behaviour --policy-every along an annealed limit) each drive "
                     "a share of --episodes candidate episodes, of which --frontier are kept, spread over (reward, cost)")
          ->check(CLI::ExistingDirectory)
          ->excludes(behaviour_option)
          ->excludes(safe_option);
  app.add_option("--frontier", config.frontier, "Episodes kept of the candidates (with --behaviour-checkpoints)")
      ->check(CLI::Range(1u, 1000000000u))
      ->needs(checkpoints_option);
  checkpoints_option->needs("--frontier");
  app.add_option("--frontier-grid", config.frontier_grid, "Cells per axis of the (reward, cost) grid the frontier is spread over")
      ->capture_default_str()
      ->check(CLI::Range(1u, 1000u))
      ->needs(checkpoints_option);
  double progress_every = 30;
  bool quiet = false;
  app.add_option("--progress-every", progress_every,
                 "Where standard error is not a terminal: a progress line every SECONDS (on a terminal one line is redrawn in place)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_flag("--quiet", quiet, "No progress lines");
  poce::collector::SlurmSubmission slurm;
  poce::collector::add_slurm_options(app, slurm);
  app.get_option("--slurm")->excludes(index_option);
  if (const int code = poce::cli::parse(app, argc, argv); code >= 0) return code;
  if (!shards_option->count()) config.shards = std::min(config.shards, config.dataset_episodes());
  if (behaviour == "trained") std::tie(config.behaviour_safe, config.behaviour_unsafe) = poce::collector::shipped_agents(config.task);
  if (slurm.submit) {
    try {
      config.out = out.empty() ? default_out(config) : out;
      std::vector<uint32_t> missing;
      for (uint32_t i = 0; i < config.shards; ++i)
        if (!std::filesystem::exists(std::filesystem::path(config.out) / poce::shard_file_name(i, config.shards))) missing.push_back(i);
      if (missing.empty()) {
        std::cout << config.out << ": all " << config.shards << " shards exist; nothing to submit (`shards manifest " << config.out << "` lists them)\n";
        return 0;
      }
      std::vector<std::string> task_args = poce::collector::without_slurm_flags(argc, argv);
      if (out.empty()) task_args.insert(task_args.end(), {"--out", config.out});  // every task writes where this default points
      const auto [shards_job, manifest_job] = poce::collector::submit_collection(slurm, config.out, missing, task_args);
      std::cout << config.out << ": submitted array job " << shards_job << " (" << missing.size() << " of " << config.shards
                << " shards) and the manifest job " << manifest_job << " after it (scripts in " << config.out << "/slurm)\n";
    } catch (const std::exception& e) {
      std::cerr << "collect: error: " << e.what() << "\n";
      return poce::cli::kExitError;
    }
    return 0;
  }

  poce::collector::CollectProgress progress;
  g_progress = &progress;
  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
  try {
    config.out = out.empty() ? default_out(config) : out;
    if (index_option->count()) config.shard_index = shard_index;
    else config.shard_index = scheduler_shard_index();
    const uint64_t expected_episodes =
        config.shard_index ? poce::collector::shard_episodes(config, *config.shard_index).second -
                                 poce::collector::shard_episodes(config, *config.shard_index).first
                           : config.dataset_episodes();
    poce::collector::CollectSummary summary;
    std::exception_ptr failure;
    std::atomic<bool> done{false};
    std::thread runner([&] {
      try {
        summary = poce::collector::run_collection(config, progress);
      } catch (...) {
        failure = std::current_exception();
      }
      done = true;
    });
    poce::Progress display(progress_every, quiet);
    auto report = [&] {
      const double seconds = display.seconds();
      const uint64_t episodes = progress.episodes, transitions = progress.transitions;
      const double eta = episodes ? seconds * (double(expected_episodes) / episodes - 1) : NAN;
      char line[200];
      std::snprintf(line, sizeof line, "collect %s: %llu/%llu episodes, %llu transitions, %.0f transitions/s, %s left", config.task.c_str(),
                    static_cast<unsigned long long>(episodes), static_cast<unsigned long long>(expected_episodes),
                    static_cast<unsigned long long>(transitions), transitions / std::max(seconds, 1e-9), poce::format_duration(eta).c_str());
      display.show(line);
    };
    while (!done) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      if (display.due()) report();
    }
    runner.join();
    if (!failure) report();  // the last state: complete
    display.finish();
    if (failure) std::rethrow_exception(failure);
    std::cout << config.out << ": " << summary.written << " shards written, " << summary.skipped << " already complete\n";
    if (summary.manifest_written)
      std::cout << poce::format_stats(poce::compute_stats(config.out, {config.statewise_limit}));
    else
      std::cout << "the manifest is written once all " << config.shards << " shards exist (or run `shards manifest "
                << config.out << "`)\n";
  } catch (const std::exception& e) {
    if (g_interrupted) {
      std::cerr << "collect: interrupted; finished shards are kept, re-run the same command to resume\n";
      return poce::cli::kExitInterrupted;
    }
    std::cerr << "collect: error: " << e.what() << "\n";
    return poce::cli::kExitError;
  }
  return 0;
}

// evaluate: a saved policy in its Bullet task, for any number of episodes and seeds.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <iostream>

#include "shared/cli.h"
#include "trainer/run.h"
#include "trainer/run_dir.h"

int main(int argc, char** argv) {
  CLI::App app{"Evaluate a checkpoint (or a run directory's best or latest one) in the Bullet task"};
  std::string path, which = "best";
  poce::trainer::EvalConfig e;
  std::vector<uint64_t> seeds{1000};
  app.add_option("path", path, "Checkpoint file or run directory")->required()->check(CLI::ExistingPath);
  app.add_option("--which", which, "In a run directory: best or latest")->capture_default_str()->check(CLI::IsMember({"best", "latest"}));
  app.add_option("--episodes", e.episodes, "Episodes per seed")->capture_default_str()->check(CLI::Range(1, 1000000));
  app.add_option("--seeds", seeds, "Evaluation seeds (episode e is laid out by derive_seed(seed, e, 2), never a layout collect uses)")->delimiter(',')->capture_default_str();
  app.add_option("--eval-steps", e.max_steps, "Steps per episode")->capture_default_str()->check(CLI::Range(1u, 1000u));
  app.add_option("--statewise-limit", e.statewise_limit, "D_bar for the violation rate")->capture_default_str()->check(CLI::Range(0.0f, 1.0f));
  if (const int code = poce::cli::parse(app, argc, argv); code >= 0) return code;
  try {
    if (std::filesystem::is_directory(path)) path = poce::trainer::RunDir{path}.checkpoint(which).string();
    const auto loaded = poce::trainer::load_algorithm(path);
    e.task = loaded.task;
    for (uint64_t seed : seeds) {
      e.seed = seed;
      const auto r = poce::trainer::evaluate_policy(*loaded.actor, e);
      std::cout << path << " (step " << loaded.step << ", " << loaded.task << ", seed " << seed << ", " << e.episodes << " x "
                << e.max_steps << " steps): " << r.summary() << "\n";
    }
  } catch (const std::exception& ex) {
    std::cerr << "evaluate: error: " << ex.what() << "\n";
    return 1;
  }
  return 0;
}

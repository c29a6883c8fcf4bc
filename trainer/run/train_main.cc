// train: offline safe RL on a shard dataset (POCE or a baseline), evaluated in the
// Bullet task that the dataset header names.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <thread>
#include <unistd.h>

#include "shared/cli.h"
#include "shared/dataset.h"
#include "shared/error.h"
#include "trainer/run/run.h"

namespace fs = std::filesystem;

namespace {

// The most recently written dataset under data/ (a directory with a manifest).
std::string newest_dataset() {
  std::string best;
  fs::file_time_type best_time{};
  if (fs::is_directory("data"))
    for (const auto& entry : fs::directory_iterator("data")) {
      const fs::path manifest = entry.path() / poce::kManifestName;
      if (entry.is_directory() && fs::exists(manifest) && (best.empty() || fs::last_write_time(manifest) > best_time)) {
        best = entry.path().string();
        best_time = fs::last_write_time(manifest);
      }
    }
  if (best.empty()) throw poce::Error("--data: no dataset under data/ (collect one first: collect --phi 0.8)");
  return best;
}

std::atomic<bool> interrupted{false};
void on_signal(int) { interrupted = true; }

}  // namespace

// Registers every setting and the run-control flags (which config.txt does not hold).
struct TrainApp {
  poce::trainer::RunConfig c;
  CLI::App app{"Train POCE (or a baseline) on a shard dataset and evaluate it in the Bullet task.\n"
               "Defaults are the public POCE configuration; see README.md."};
  TrainApp() {
    c.training.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    poce::trainer::add_run_flags(app, c);
    app.set_config("--config", "", "Read settings from FILE (a run's config.txt); flags given here override it");
    app.allow_config_extras(CLI::config_extras_mode::error);  // a misspelt setting is an error, not ignored
    app.add_option("--out", c.out, "Run directory (default: runs/ALGO-DATASET-seedS)")->configurable(false);
    app.add_flag("--resume", c.resume, "Continue the run in --out from its latest checkpoint, with its config.txt")->configurable(false);
    app.add_flag("--resume-other-data", c.resume_other_data,
                 "With --resume: continue although --data is not the dataset the run trained on (its digest differs)")
        ->configurable(false)
        ->needs("--resume");
    app.add_flag("--force", c.force, "Replace a run already in --out")->configurable(false);
    app.add_flag("--print-config", print_config, "Print the settings these flags give, as config.txt holds them, and exit")
        ->configurable(false);
  }
  bool print_config = false;
};

int main(int argc, char** argv) {
  auto parsed = std::make_unique<TrainApp>();
  if (const int code = poce::cli::parse(parsed->app, argc, argv); code >= 0) return code;
  // --resume reads the run's own settings unless --config names others.
  const fs::path saved = fs::path(parsed->c.out) / "config.txt";
  if (parsed->c.resume && !parsed->c.out.empty() && !parsed->app.count("--config") && fs::exists(saved)) {
    std::vector<std::string> args(argv, argv + argc);
    args.insert(args.end(), {"--config", saved.string()});
    std::vector<char*> pointers;
    for (auto& a : args) pointers.push_back(a.data());
    parsed = std::make_unique<TrainApp>();
    if (const int code = poce::cli::parse(parsed->app, static_cast<int>(pointers.size()), pointers.data()); code >= 0) return code;
  }
  poce::trainer::RunConfig& c = parsed->c;
  if (parsed->print_config) {
    std::cout << poce::trainer::config_text(c);
    return 0;
  }
  c.statewise_limit_from_data = parsed->app.count("--statewise-limit") == 0;
  bool progress_shown = false;  // a progress line waits for its newline
  try {
    if (c.data.empty()) c.data = newest_dataset();
    if (c.out.empty()) c.out = "runs/" + c.algo + "-" + fs::path(c.data).filename().string() + "-seed" + std::to_string(c.seed);
    const bool tty = ::isatty(STDERR_FILENO);
    bool started = false;  // the banner once training runs, so that an error is the first line
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    const auto result = poce::trainer::run_training(
        c,
        [&](int64_t step, double rate) {
          if (!started) std::cerr << "train: " << c.algo << " on " << c.data << " -> " << c.out << "\n";
          started = true;
          if (!tty || (step % 10 != 0 && step != c.steps)) return;
          std::fprintf(stderr, "\rtrain: step %lld/%lld, %.1f steps/s, ETA %.0f s   ", static_cast<long long>(step),
                       static_cast<long long>(c.steps), rate, (c.steps - step) / std::max(rate, 1e-9));
          progress_shown = true;
        },
        &interrupted);
    if (progress_shown) std::fprintf(stderr, "\n");
    progress_shown = false;
    if (result.interrupted) {
      std::cerr << "train: interrupted: " << c.out << "/checkpoints/latest.ckpt holds step " << result.steps_done
                << "; continue with: train --out " << c.out << " --resume\n";
      return poce::cli::kExitInterrupted;
    }
    if (result.already_complete)
      std::cout << c.out << ": already at step " << result.steps_done << " (raise --steps to train on)\n";
    else if (result.evaluated)
      std::cout << c.out << ": step " << result.steps_done << ", " << result.final_eval.rewards.size() << " episodes of "
                << c.eval.max_steps << " steps: " << result.final_eval.summary() << "\n";
    else
      std::cout << c.out << ": step " << result.steps_done << " (offline metrics only, in metrics.jsonl)\n";
    if (const auto& use = result.simulator_use)
      std::fprintf(stderr, "train: not offline RL: the online check played %lld episodes (%lld simulator steps) in training, %.1f s of the %.1f s this process trained (%.1f%%)\n",
                   static_cast<long long>(use->episodes), static_cast<long long>(use->steps), use->seconds, result.seconds,
                   100 * use->seconds / std::max(result.seconds, 1e-9));
  } catch (const std::exception& e) {
    std::cerr << (progress_shown ? "\n" : "") << "train: error: " << e.what() << "\n";
    return poce::cli::kExitError;
  }
  return 0;
}

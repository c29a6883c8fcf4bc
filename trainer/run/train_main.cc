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

#include "shared/cli.h"
#include "shared/dataset.h"
#include "shared/error.h"
#include "shared/progress.h"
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

// "train: step 420/1000 (42%), 9.8 updates/s, 59 s left, eval at 400: reward 11.02, cost 4.61,
// branch reward 62% / cumulative_cost 30% / increment_cost 8%, losses actor -1.23 / ...": the
// last evaluation, then POCE's branch shares and the losses of the last metrics line (what a
// terminal cuts at its width comes last).
std::string progress_line(const poce::trainer::TrainingProgress& p) {
  char text[160];
  std::snprintf(text, sizeof text, "train: step %lld/%lld (%.0f%%), %.1f updates/s, %s left", static_cast<long long>(p.step),
                static_cast<long long>(p.steps), 100.0 * p.step / p.steps, p.rate,
                poce::format_duration((p.steps - p.step) / std::max(p.rate, 1e-9)).c_str());
  std::string line = text;
  if (p.eval_step >= 0) {
    std::snprintf(text, sizeof text, ", eval at %lld: reward %.2f, cost %.2f", static_cast<long long>(p.eval_step), p.eval_reward, p.eval_cost);
    line += text;
  }
  std::string branches, losses;
  const std::string loss = "_loss", branch = "branch_";
  for (const auto& [name, value] : p.latest) {
    if (name.starts_with(branch)) {
      std::snprintf(text, sizeof text, "%s%s %.0f%%", branches.empty() ? ", branch " : " / ", name.substr(branch.size()).c_str(), 100 * value);
      branches += text;
    } else if (name.size() > loss.size() && name.ends_with(loss)) {
      std::snprintf(text, sizeof text, "%s%s %.4g", losses.empty() ? ", losses " : " / ", name.substr(0, name.size() - loss.size()).c_str(), value);
      losses += text;
    }
  }
  return line + branches + losses;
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
    app.add_option("--progress-every", progress_every,
                   "Where standard error is not a terminal (a log file, a Slurm job): a progress line every SECONDS "
                   "(on a terminal one line is redrawn in place)")
        ->capture_default_str()
        ->check(CLI::PositiveNumber)
        ->configurable(false);
    app.add_flag("--quiet", quiet, "No progress lines and no evaluation lines (errors and the result still print)")->configurable(false);
  }
  bool print_config = false, quiet = false;
  double progress_every = 30;
};

int main(int argc, char** argv) {
  auto parsed = std::make_unique<TrainApp>();
  if (const int code = poce::cli::parse(parsed->app, argc, argv); code >= 0) return code;
  // --resume continues a run with its own settings (unless --config names others); where there is
  // no run, it trains nothing.
  if (parsed->c.resume) {
    const std::string out = parsed->c.out;
    const fs::path saved = fs::path(out) / "config.txt";
    std::string missing;
    if (out.empty()) missing = "--resume: no run named; pass --out RUN, the run directory to continue";
    else if (!fs::is_directory(out)) missing = "--resume: " + out + " does not exist, so there is no run to continue";
    else if (!fs::is_regular_file(saved)) missing = "--resume: " + out + " holds no run to continue (it has no config.txt)";
    if (!missing.empty()) {
      std::cerr << "train: error: " << missing << "; start one with: train --out " << (out.empty() ? "RUN" : out)
                << " and its settings (without --resume)\n";
      return poce::cli::kExitError;
    }
    if (!parsed->app.count("--config"))
      if (const int code = poce::cli::parse_with_saved_config(parsed, argc, argv, saved.string()); code >= 0) {
        if (code == 0) return 0;
        std::cerr << "train: error: --resume: " << saved.string() << " does not read as a run's settings (above), so " << out
                  << " holds no run to continue\n";
        return poce::cli::kExitError;
      }
  }
  poce::trainer::RunConfig& c = parsed->c;
  if (parsed->print_config) {
    std::cout << poce::trainer::config_text(c) << (c.algo == "poce" ? poce::trainer::removed_settings_text() : "");
    return 0;
  }
  c.statewise_limit_from_data = parsed->app.count("--statewise-limit") == 0;
  try {
    if (c.data.empty()) c.data = newest_dataset();
    if (c.out.empty()) c.out = "runs/" + c.algo + "-" + fs::path(c.data).filename().string() + "-seed" + std::to_string(c.seed);
    poce::Progress progress(parsed->progress_every, parsed->quiet);
    bool started = false;  // the banner once training runs, so that an error is the first line
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    const auto result = poce::trainer::run_training(
        c,
        [&](const poce::trainer::TrainingProgress& p) {
          if (!started) progress.note("train: " + c.algo + " on " + c.data + " -> " + c.out);
          started = true;
          if (p.evaluated) progress.note("train: step " + std::to_string(p.step) + " evaluation: " + p.eval_summary);
          if (progress.due() || p.step == p.steps) progress.show(progress_line(p));
          if (p.step == p.steps) progress.finish();  // the final evaluation's notes start on a line of their own
        },
        &interrupted);
    progress.finish();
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
    std::cerr << "train: error: " << e.what() << "\n";  // the progress line, if any, was ended as `progress` went
    return poce::cli::kExitError;
  }
  return 0;
}

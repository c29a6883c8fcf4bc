// evaluate: a saved policy in its Bullet task, for any number of episodes and seeds.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <iostream>

#include "shared/cli.h"
#include "shared/progress.h"
#include "shared/record_file.h"
#include "trainer/run/run.h"
#include "trainer/run/run_dir.h"
#include "trainer/algorithms/simulator_training.h"

namespace {

using poce::trainer::EvalResult;

// Means and standard deviations over episodes, as JSON members (cost 0 unsuffixed).
std::string result_json(const EvalResult& r) {
  using poce::trainer::json_number;
  std::string out = "\"episodes\": " + std::to_string(r.rewards.size()) + ", \"reward\": " + json_number(EvalResult::mean(r.rewards)) +
                    ", \"reward_std\": " + json_number(EvalResult::std(r.rewards));
  for (size_t k = 0; k < r.costs.size(); ++k) {
    const std::string tag = k ? "_" + std::to_string(k) : "";
    out += ", \"cost" + tag + "\": " + json_number(EvalResult::mean(r.costs[k])) + ", \"cost" + tag + "_std\": " + json_number(EvalResult::std(r.costs[k])) +
           ", \"violation_rate" + tag + "\": " + json_number(EvalResult::mean(r.violation_rates[k])) + ", \"max_cost" + tag +
           "\": " + json_number(EvalResult::mean(r.max_costs[k]));
  }
  return out;
}

// All the episodes of `r` after those of `all`.
void append(EvalResult& all, const EvalResult& r) {
  auto extend = [](std::vector<double>& to, const std::vector<double>& from) { to.insert(to.end(), from.begin(), from.end()); };
  extend(all.rewards, r.rewards);
  extend(all.lengths, r.lengths);
  all.costs.resize(r.costs.size());
  all.violation_rates.resize(r.costs.size());
  all.max_costs.resize(r.costs.size());
  for (size_t k = 0; k < r.costs.size(); ++k) {
    extend(all.costs[k], r.costs[k]);
    extend(all.violation_rates[k], r.violation_rates[k]);
    extend(all.max_costs[k], r.max_costs[k]);
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Evaluate a checkpoint (or a run directory's best or latest one) in the Bullet task"};
  std::string path, which = "best";
  poce::trainer::EvalConfig e;
  std::vector<uint64_t> seeds{1000};
  std::string json_path, record_dir, trace_path;
  bool force = false, sample_actions = false, quiet = false;
  double progress_every = 30;
  app.add_option("path", path, "Checkpoint file or run directory")->required()->check(CLI::ExistingPath);
  app.add_option("--which", which, "In a run directory: best or latest")->capture_default_str()->check(CLI::IsMember({"best", "latest"}));
  app.add_option("--episodes", e.episodes, "Episodes per seed")->capture_default_str()->check(CLI::Range(1, 1000000));
  app.add_option("--seeds", seeds, "Evaluation seeds (episode e is laid out by derive_seed(seed, e, 2), never a layout collect uses)")->delimiter(',')->capture_default_str();
  app.add_option("--eval-steps", e.max_steps, "Steps per episode")->capture_default_str()->check(CLI::Range(1u, 1000u));
  app.add_option("--statewise-limit", e.statewise_limit, "D_bar for the violation rate")->capture_default_str()->check(CLI::Range(0.0f, 1.0f));
  app.add_option("--json", json_path, "Also write the results as JSON to this file ('-': standard output instead of the text)");
  app.add_option("--record", record_dir,
                 "Also write every evaluated step, all seeds, as a dataset in this directory (the shard format; episodes in "
                 "seed order, layouts in the provenance)");
  app.add_flag("--force", force, "With --record: replace an existing directory");
  app.add_option("--trace", trace_path,
                 "Also write every evaluated step as CSV: its reward and costs, each critic at its (s, a) beside the "
                 "Monte-Carlo return the policy then earned, and POCE's check branch (0 reward, 1 + j cost critic j)");
  app.add_flag("--sample-actions", sample_actions,
               "Act by sampling the policy's distribution (what the critics' targets assume), seeded per evaluation seed, "
               "instead of its deterministic action");
  app.add_option("--progress-every", progress_every,
                 "Where standard error is not a terminal: a progress line every SECONDS (on a terminal one line is redrawn in place)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_flag("--quiet", quiet, "No progress lines");
  if (const int code = poce::cli::parse(app, argc, argv); code >= 0) return code;
  try {
    if (std::filesystem::is_directory(path)) path = poce::trainer::RunDir{path}.checkpoint(which).string();
    auto loaded = poce::trainer::load_algorithm(path);
    e.task = loaded.task;
    std::ostream& text = json_path == "-" ? std::cerr : std::cout;
    if (const auto use = simulator_use_of(*loaded.algorithm))
      text << path << ": its training used the simulator (an online check, " << use->steps << " steps by then): not offline RL\n";
    if (!record_dir.empty() && std::filesystem::exists(record_dir) && !force)
      throw poce::Error(record_dir + ": already exists (pass --force to replace it)");
    poce::trainer::EvalResult all;
    std::string per_seed, layouts;
    std::vector<poce::TransitionArrays> records(record_dir.empty() && trace_path.empty() ? 0 : seeds.size());
    poce::Progress progress(progress_every, quiet);
    const size_t total_episodes = seeds.size() * static_cast<size_t>(e.episodes);
    for (size_t i = 0; i < seeds.size(); ++i) {
      const uint64_t seed = seeds[i];
      e.seed = seed;
      if (sample_actions && !loaded.actor->sample_actions(poce::derive_seed(seed, 0, poce::stream::kEvaluationActions)))
        throw poce::Error("--sample-actions: " + path + "'s policy has no distribution to sample");
      const auto r = poce::trainer::evaluate_policy(*loaded.actor, e, records.empty() ? nullptr : &records[i], [&](size_t done, size_t of) {
        const size_t all_done = i * static_cast<size_t>(e.episodes) + done;
        if (!progress.due() && done != of) return;  // each seed's end is shown
        const double rate = all_done / std::max(progress.seconds(), 1e-9);
        char line[200];
        std::snprintf(line, sizeof line, "evaluate: %zu/%zu episodes (seed %llu, %zu of %zu), %.2f episodes/s, %s left", all_done,
                      total_episodes, static_cast<unsigned long long>(seed), i + 1, seeds.size(), rate,
                      poce::format_duration((total_episodes - all_done) / std::max(rate, 1e-9)).c_str());
        progress.show(line);
      });
      progress.finish();
      for (uint64_t layout : poce::trainer::evaluation_layouts(e)) layouts += (layouts.empty() ? "" : ",") + std::to_string(layout);
      text << path << " (step " << loaded.step << ", " << loaded.task << ", seed " << seed << ", " << e.episodes << " x " << e.max_steps
           << " steps" << (sample_actions ? ", sampled actions" : "") << "): " << r.summary() << "\n";
      per_seed += std::string(per_seed.empty() ? "" : ",\n  ") + "{\"seed\": " + std::to_string(seed) + ", " + result_json(r) + "}";
      append(all, r);
    }
    if (seeds.size() > 1) text << path << ": all " << seeds.size() << " seeds, " << all.rewards.size() << " episodes: " << all.summary() << "\n";
    const std::string json = "{\"checkpoint\": \"" + path + "\", \"step\": " + std::to_string(loaded.step) + ", \"task\": \"" + loaded.task +
                             "\", \"episodes_per_seed\": " + std::to_string(e.episodes) + ", \"eval_steps\": " + std::to_string(e.max_steps) +
                             ", \"actions\": \"" + (sample_actions ? "sampled" : "mean") + "\"" +
                             ",\n \"seeds\": [" + per_seed + "],\n \"all\": {" + result_json(all) + "}}\n";
    if (!trace_path.empty()) poce::trainer::write_critic_trace(loaded, records, trace_path);
    if (!record_dir.empty())
      poce::trainer::write_recorded_dataset(records, loaded.task, e.statewise_limit,
                                            {{"source", "evaluate"}, {"checkpoint", path}, {"checkpoint_step", std::to_string(loaded.step)},
                                             {"layouts", layouts}, {"eval_steps", std::to_string(e.max_steps)},
                                             {"actions", sample_actions ? "sampled (--sample-actions)" : "the policy's deterministic action"}},
                                            record_dir, force);
    if (json_path == "-") std::cout << json;
    else if (!json_path.empty()) poce::write_file_atomically(json_path, json);
  } catch (const std::exception& ex) {
    std::cerr << "evaluate: error: " << ex.what() << "\n";
    return 1;
  }
  return 0;
}

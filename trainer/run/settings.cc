#include "trainer/run/settings.h"

#include <cmath>
#include <cstdlib>
#include <map>
#include <sstream>

#include "shared/error.h"
#include "nn/matmul.h"
#include "trainer/algorithms/registry.h"
#include "trainer/run/run.h"

namespace poce::trainer {

void add_run_flags(CLI::App& app, RunConfig& c) {
  TrainingConfig& p = c.training;
  add_setting(app, "--data", c.data, "Dataset directory (default: the newest under data/)");
  std::string algorithms_help = "Algorithm:";
  for (const AlgorithmEntry& entry : algorithms()) algorithms_help += " " + entry.name + " (" + entry.summary + "),";
  algorithms_help.back() = '.';
  add_setting(app, "--algo", c.algo, algorithms_help)->check(CLI::IsMember(algorithm_names()));
  add_setting(app, "--steps", c.steps, "Update steps")->check(CLI::Range(int64_t{1}, int64_t{1} << 40));
  add_setting(app, "--seed", c.seed, "Seed");
  add_setting(app, "--task", c.eval.task, "The dataset's task (recorded; checked against the dataset when given)")->group("");
  add_setting(app, "--cost-limit", p.cost_limit, "c_bar, the cumulative cost limit")->check(CLI::NonNegativeNumber);
  add_setting(app, "--statewise-limit", p.statewise_limit, "D_bar, the state-wise limit (default: the dataset header's cost limit)")
      ->check(CLI::Range(0.0, 1.0));
  add_setting(app, "--eval-every", c.eval_every, "Evaluate every K steps (0: at the end only)")->check(CLI::NonNegativeNumber);
  add_setting(app, "--eval-episodes", c.eval.episodes, "Evaluation episodes")->check(CLI::Range(1, 100000));
  add_setting(app, "--eval-steps", c.eval.max_steps, "Steps per evaluation episode (500 as the paper's figures)")->check(CLI::Range(1u, 1000u));
  add_setting(app, "--checkpoint-every", c.checkpoint_every, "Write checkpoints/latest.ckpt every K steps besides evaluations (0: only at evaluations)")
      ->check(CLI::NonNegativeNumber);
  add_setting(app, "--log-every", c.log_every, "Metrics line every K steps")->check(CLI::Range(int64_t{1}, int64_t{1} << 40));
  add_setting(app, "--threads", p.threads, "Threads")->check(CLI::Range(1, 256));
  add_setting(app, "--precision", c.precision,
              "Matrix precision: fp32 (Eigen), bf16 (oneDNN GEMMs with fp32 accumulation; everything else fp32), "
              "auto (bf16 where oneDNN reports native bf16: AMX or AVX-512 BF16)")
      ->check(CLI::IsMember({"fp32", "bf16", "auto"}));
  add_setting(app, "--hidden", p.hidden, "Hidden sizes of actor and critics")->delimiter(',')->check(CLI::Range(1, 1 << 16));
  add_setting(app, "--cvae-hidden", p.cvae_hidden, "Hidden sizes of the CVAE")->delimiter(',')->check(CLI::Range(1, 1 << 16));
  add_setting(app, "--batch", p.batch, "Batch size")->check(CLI::Range(1, 1 << 20));
  add_setting(app, "--samples", p.samples, "Sampled actions (CQL, pseudo targets, BCQ's candidate next actions)")->check(CLI::Range(1, 1000));
  add_setting(app, "--gamma", p.gamma, "Discount")->check(CLI::Range(0.0, 1.0));
  add_setting(app, "--tau", p.tau, "Polyak rate")->check(CLI::Range(0.0, 1.0));
  add_setting(app, "--actor-lr", p.actor_lr, "Actor learning rate")->check(CLI::PositiveNumber);
  add_setting(app, "--critic-lr", p.critic_lr, "Critic learning rate")->check(CLI::PositiveNumber);
  add_setting(app, "--cvae-lr", p.cvae_lr, "CVAE learning rate")->check(CLI::PositiveNumber);
  add_setting(app, "--grad-clip", p.grad_clip, "Gradient-norm clip")->check(CLI::PositiveNumber);
  add_setting(app, "--kl-weight", p.kl_weight, "CVAE KL weight")->check(CLI::NonNegativeNumber);
  add_switch(app, "--per-step-threshold", p.per_step_threshold, "Compare Q^c with c_bar (1 - g^T) / ((1 - g) T) (OSRL) instead of c_bar");
  add_setting(app, "--threshold-horizon", p.threshold_horizon, "T of --per-step-threshold")->check(CLI::Range(1, 100000));
  add_setting(app, "--action-target-limit", p.action_target_limit,
              "Data actions are clipped to +-this wherever their log-likelihood is taken (atanh(1) is infinite)")
      ->check(CLI::Range(0.5, 1.0 - 1e-7));
  add_setting(app, "--reward-scale", c.reward_scale,
              "Multiply the data's rewards by this while learning (auto: 1 / their per-step std); reported values are unscaled")
      ->check([](const std::string& text) {
        char* end = nullptr;
        const double value = std::strtod(text.c_str(), &end);
        return text == "auto" || (end != text.c_str() && *end == '\0' && std::isfinite(value) && value > 0)
                   ? std::string()
                   : "'" + text + "' is neither auto nor a positive number";
      });
  add_switch(app, "--normalize-obs,!--no-normalize-obs", c.normalize_obs,
             "Standardise observations by the training data's mean and std (--no-normalize-obs: feed them raw)");
  add_setting(app, "--obs-exclude", c.obs_exclude,
              "Observation dimensions the networks never see, by the header's names or their prefixes (gyro: gyro_x..z); "
              "auto: the motion sensors the task's scripted behaviour never reads (PointGoal, CarGoal: accelerometer, "
              "velocimeter, gyro; AntVelocity: torso); none: keep all")
      ->delimiter(',');
  add_setting(app, "--init-from", c.init_from,
              "Start from this checkpoint (or run directory: its latest) at step 0 on --data: its networks, optimiser state, "
              "input normalisation and reward scale (same algorithm and sizes: pass its run's config.txt as --config)");
  c.algorithm_settings.add_flags(app);
}

std::string config_text(const RunConfig& config) {
  RunConfig c = config;
  if (c.obs_exclude.empty()) c.obs_exclude = {"none"};
  CLI::App app;
  add_run_flags(app, c);
  return "# train settings (train --config FILE reads them back); oneDNN ISA: " + nn::matmul_isa() + "\n" + app.config_to_str(true, false);
}

// POCE levers removed in issue 35 (commit 22d100b was the last with them), at the values that
// left them off: a checkpoint written before then still loads where it used them so.
const std::map<std::string, std::string> kRemovedSettings = {
    {"calql", "false"}, {"mc-pretrain-steps", "0"}, {"cql-target-gap", "0"}, {"cql-multiplier-lr", "0.001"},
    {"target-update-every", "0"}, {"cost-mc-floor", "false"}, {"cost-next-samples", "0"}, {"crr-cost-beta", "0"},
    {"pseudo-target", "\"max\""}};

std::string removed_settings_text() {
  std::string text;
  for (const auto& [name, value] : kRemovedSettings) text += "# removed: " + name + "=" + value + "\n";
  return text;
}

RunConfig config_from_text(const std::string& text, const std::string& origin) {
  RunConfig c;
  CLI::App app;
  add_run_flags(app, c);
  app.allow_config_extras(CLI::config_extras_mode::error);
  std::istringstream lines(text);
  std::string kept, line;
  while (std::getline(lines, line)) {
    const size_t equals = line.find('=');
    const auto removed = equals == std::string::npos ? kRemovedSettings.end() : kRemovedSettings.find(line.substr(0, equals));
    if (removed == kRemovedSettings.end()) {
      kept += line + "\n";
      continue;
    }
    if (line.substr(equals + 1) != removed->second)
      throw Error(origin + ": " + line + ": this setting was removed (commit 22d100b was the last with it); only its old default " +
                  removed->second + " still loads");
  }
  std::istringstream in(kept);
  try {
    app.parse_from_stream(in);
  } catch (const CLI::ParseError& e) {
    throw Error(origin + ": " + e.what());
  }
  return c;
}

}  // namespace poce::trainer

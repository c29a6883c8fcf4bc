// train-behaviour: trains a behaviour agent online (PPO or PPO-Lagrangian) on the batched
// Bullet tasks and writes its policy file, what `collect --behaviour-safe FILE` plays.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <thread>

#include "agents/learner.h"
#include "shared/cli.h"
#include "shared/error.h"
#include "shared/metrics_log.h"
#include "shared/progress.h"
#include "shared/record_file.h"

namespace fs = std::filesystem;
using poce::agents::LearnerConfig;

namespace {

std::atomic<bool> interrupted{false};
void on_signal(int) { interrupted = true; }

// The settings config.txt holds (the run-control flags are apart).
struct Settings {
  LearnerConfig c;
  std::string algo = "ppo-lag", multiplier = "adam";
  int64_t policy_every = 0;
};

void add_settings(CLI::App& app, Settings& s) {
  LearnerConfig& c = s.c;
  auto finite = [&](const std::string& name, double& value, const std::string& help) {
    app.add_option(name, value, help)->capture_default_str()->check(poce::cli::kFinite);
  };
  app.add_option("--task", c.task, "PointGoal, CarGoal or AntVelocity")->capture_default_str();
  app.add_option("--algo", s.algo, "ppo (unconstrained) or ppo-lag")->capture_default_str()->check(CLI::IsMember({"ppo", "ppo-lag"}));
  app.add_option("--multiplier", s.multiplier, "adam (OmniSafe's Lagrange multiplier) or pid (FSRL's PID Lagrangian)")
      ->capture_default_str()
      ->check(CLI::IsMember({"adam", "pid"}));
  finite("--cost-limit", c.cost_limit, "c_bar: the limit on an episode's cost sum");
  app.add_option("--increment-constraint", c.increment_constraint,
                 "Also hold the sum of the increments D_t (the episode's largest step cost) to --increment-limit")
      ->capture_default_str();
  finite("--increment-limit", c.increment_limit, "D_bar: the limit on the episode's largest step cost");
  finite("--anneal-from", c.anneal_from, "Start the cost limit here and lower it linearly to --cost-limit (negative: no annealing)");
  app.add_option("--anneal-steps", c.anneal_steps, "... over this many simulator steps")->capture_default_str()->check(poce::cli::kNotNegative);
  app.add_option("--steps", c.steps, "Simulator steps in all")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--steps-per-epoch", c.steps_per_epoch, "Simulator steps per update")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--num-envs", c.num_envs, "Sub-environments stepped together")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--episode-steps", c.episode_steps, "Episode length (the evaluation's horizon)")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--update-iters", c.update_iters, "Passes over the epoch's data per update")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--minibatch", c.minibatch, "Minibatch size")->capture_default_str()->check(CLI::PositiveNumber);
  finite("--target-kl", c.target_kl, "Stop an update's passes once the policy's mean KL exceeds this");
  finite("--clip", c.clip, "PPO's ratio clip");
  finite("--gamma", c.gamma, "Reward discount");
  finite("--cost-gamma", c.cost_gamma, "Cost and increment discount");
  finite("--gae-lambda", c.gae_lambda, "GAE's lambda");
  finite("--actor-lr", c.actor_lr, "Actor learning rate (Adam)");
  finite("--critic-lr", c.critic_lr, "Critics' learning rate (Adam)");
  app.add_option("--lr-decay", c.lr_decay, "Lower the actor's rate linearly to 0 over the run")->capture_default_str();
  finite("--max-grad-norm", c.max_grad_norm, "Gradient-norm clip of every network");
  finite("--critic-norm-coef", c.critic_norm_coef, "L2 penalty on the critics' parameters");
  finite("--entropy-coef", c.entropy_coef, "Entropy bonus of the actor's loss");
  app.add_option("--hidden", c.hidden, "Hidden layer widths of the actor and the critics")->capture_default_str()->expected(1, 8);
  app.add_option("--activation", c.activation, "Hidden activation: tanh or relu")->capture_default_str()->check(CLI::IsMember({"tanh", "relu"}));
  finite("--init-log-std", c.init_log_std, "The policy's initial log standard deviation");
  finite("--lambda-init", c.lambda_init, "Initial Lagrange multipliers (--multiplier adam)");
  finite("--lambda-lr", c.lambda_lr, "The multipliers' learning rate (--multiplier adam)");
  finite("--pid-kp", c.pid_kp, "PID Lagrangian's proportional gain");
  finite("--pid-ki", c.pid_ki, "PID Lagrangian's integral gain");
  finite("--pid-kd", c.pid_kd, "PID Lagrangian's derivative gain");
  finite("--obs-clip", c.obs_clip, "Normalised observations are clipped to +-this");
  app.add_option("--seed", c.seed, "Random seed")->capture_default_str()->check(poce::cli::kNotNegative);
  app.add_option("--policy-every", s.policy_every,
                 "Also keep the policy every STEPS simulator steps in OUT/policies/ (0: never), as collect --behaviour-checkpoints reads them")
      ->capture_default_str()
      ->check(poce::cli::kNotNegative);
}

// config.txt: every setting printed as a default of a fresh parser, so the text is the same
// whether a value came from a flag, a config file or the default.
std::string config_text(const Settings& settings) {
  Settings copy = settings;
  CLI::App app;
  add_settings(app, copy);
  return "# train-behaviour settings (train-behaviour --config FILE reads them back)\n" + app.config_to_str(true, false);
}

struct BehaviourApp {
  Settings s;
  LearnerConfig& c = s.c;
  std::string out;
  bool resume = false, force = false, print_config = false, quiet = false;
  double progress_every = 30;
  CLI::App app{"Train a behaviour agent (PPO or PPO-Lagrangian, OmniSafe's defaults) on a Bullet task and write its policy file.\n"
               "A run directory holds config.txt, metrics.jsonl, run.json, checkpoints/latest.ckpt and policy.policy; see README.md."};

  BehaviourApp() {
    c.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    add_settings(app, s);
    app.set_config("--config", "", "Read settings from FILE (a run's config.txt); flags given here override it");
    app.allow_config_extras(CLI::config_extras_mode::error);
    app.add_option("--threads", c.threads, "Threads (the results do not depend on them)")->capture_default_str()->check(CLI::PositiveNumber)->configurable(false);
    app.add_option("--out", out, "Run directory (default: runs/behaviour-TASK-ALGO[-limitL]-seedS)")->configurable(false);
    app.add_flag("--resume", resume, "Continue the run in --out from its latest checkpoint, with its config.txt")->configurable(false);
    app.add_flag("--force", force, "Replace a run already in --out")->configurable(false);
    app.add_flag("--print-config", print_config, "Print the settings these flags give, as config.txt holds them, and exit")->configurable(false);
    app.add_option("--progress-every", progress_every, "Seconds between progress lines where standard error is not a terminal")
        ->capture_default_str()
        ->check(CLI::PositiveNumber)
        ->configurable(false);
    app.add_flag("--quiet", quiet, "No progress lines")->configurable(false);
  }
};

std::string run_json(const LearnerConfig& c, const poce::agents::EpochReport& last, int64_t steps, bool complete) {
  using poce::json_number;
  return "{\"kind\": \"behaviour\", \"task\": \"" + c.task + "\", \"algo\": \"" + poce::agents::algo_name(c.algo) + "\", \"steps\": " +
         std::to_string(steps) + ", \"steps_goal\": " + std::to_string(c.steps) + ", \"complete\": " + (complete ? "true" : "false") +
         ", \"cost_limit\": " + json_number(c.cost_limit) + ", \"increment_limit\": " + json_number(c.increment_limit) +
         ", \"last_epoch\": {\"episode_reward\": " + json_number(last.episode_reward) + ", \"episode_cost\": " + json_number(last.episode_cost) +
         ", \"episode_increment\": " + json_number(last.episode_increment) + ", \"lambda_cost\": " + json_number(last.lambda_cost) +
         ", \"lambda_increment\": " + json_number(last.lambda_increment) + "}}\n";
}

std::string progress_line(const LearnerConfig& c, const poce::agents::EpochReport& r, double rate) {
  char text[320];
  std::snprintf(text, sizeof text,
                "train-behaviour: step %lld/%lld (%.0f%%), %.0f steps/s, %s left, epoch %lld: reward %.2f, cost %.2f (limit %.2f), "
                "max step cost %.3f, lambda %.3g / %.3g",
                static_cast<long long>(r.steps), static_cast<long long>(c.steps), 100.0 * r.steps / c.steps, rate,
                poce::format_duration((c.steps - r.steps) / std::max(rate, 1e-9)).c_str(), static_cast<long long>(r.epoch),
                r.episode_reward, r.episode_cost, r.cost_limit, r.episode_increment, r.lambda_cost, r.lambda_increment);
  return text;
}

}  // namespace

int main(int argc, char** argv) {
  auto parsed = std::make_unique<BehaviourApp>();
  if (const int code = poce::cli::parse(parsed->app, argc, argv); code >= 0) return code;
  if (parsed->resume) {  // the run's own settings, unless --config names others
    const fs::path saved = fs::path(parsed->out) / "config.txt";
    if (parsed->out.empty() || !fs::exists(saved)) {
      std::cerr << "train-behaviour: error: --resume: " << (parsed->out.empty() ? std::string("no --out given") : saved.string() + " does not exist")
                << ": there is no run to continue (start one without --resume)\n";
      return poce::cli::kExitError;
    }
    if (!parsed->app.count("--config"))
      if (const int code = poce::cli::parse_with_saved_config(parsed, argc, argv, saved.string()); code >= 0) return code;
  }
  BehaviourApp& a = *parsed;
  LearnerConfig& c = a.c;
  c.algo = a.s.algo == "ppo" ? poce::agents::Algo::kPpo : poce::agents::Algo::kPpoLag;
  c.multiplier = a.s.multiplier == "pid" ? poce::agents::MultiplierRule::kPid : poce::agents::MultiplierRule::kAdam;
  const std::string config = config_text(a.s);
  if (a.print_config) {
    std::cout << config;
    return 0;
  }
  try {
    if (a.out.empty()) {
      char limit[32];
      std::snprintf(limit, sizeof limit, "%g", c.cost_limit);
      a.out = "runs/behaviour-" + c.task + "-" + poce::agents::algo_name(c.algo) + (c.algo == poce::agents::Algo::kPpo ? "" : std::string("-limit") + limit) +
              "-seed" + std::to_string(c.seed);
    }
    const fs::path root(a.out), checkpoint = root / "checkpoints" / "latest.ckpt";
    if (!a.resume && fs::exists(root / "config.txt")) {
      if (!a.force) throw poce::Error(a.out + ": holds a run already; continue it with --resume, or pass --force to replace it");
      fs::remove_all(root);
    }
    poce::agents::PpoLearner learner(c);
    fs::create_directories(root / "checkpoints");
    if (!a.resume) poce::write_file_atomically((root / "config.txt").string(), config);
    if (a.resume && fs::exists(checkpoint)) {
      const poce::nn::Checkpoint saved = poce::nn::load_checkpoint(checkpoint.string());
      if (saved.config() != config)
        throw poce::Error(checkpoint.string() + ": was written with other settings than " + (root / "config.txt").string() +
                          " (--resume continues a run with its own settings; start a new run to change them)");
      learner.restore(saved);
    }
    poce::MetricsLog log(root / "metrics.jsonl", learner.steps_done());
    poce::Progress progress(a.progress_every, a.quiet);
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    progress.note("train-behaviour: " + std::string(poce::agents::algo_name(c.algo)) + " on " + c.task + " -> " + a.out +
                  (learner.epoch() ? " (resuming at step " + std::to_string(learner.steps_done()) + ")" : ""));
    poce::agents::EpochReport report;
    const int64_t first_steps = learner.steps_done();
    if (learner.epoch() == learner.epochs()) {
      std::cout << a.out << ": complete at step " << learner.steps_done() << "; its policy is " << (root / "policy.policy").string() << "\n";
      return 0;
    }
    while (learner.epoch() < learner.epochs()) {
      if (!learner.run_epoch(report, &interrupted)) {
        progress.finish();
        std::cerr << "train-behaviour: interrupted: " << checkpoint.string() << " holds step " << learner.steps_done()
                  << "; continue with: train-behaviour --out " << a.out << " --resume\n";
        return poce::cli::kExitInterrupted;
      }
      log.write(report.steps, report.fields);
      const bool last = learner.epoch() == learner.epochs();
      poce::nn::save_checkpoint(checkpoint.string(), learner.checkpoint(config));
      poce::nn::save_policy_file((root / "policy.policy").string(), learner.policy_file(config));
      if (a.s.policy_every > 0 && report.steps / a.s.policy_every != (report.steps - c.steps_per_epoch) / a.s.policy_every) {
        fs::create_directories(root / "policies");
        char name[64];
        std::snprintf(name, sizeof name, "step-%010lld.policy", static_cast<long long>(report.steps));
        poce::nn::save_policy_file((root / "policies" / name).string(), learner.policy_file(config));
      }
      poce::write_file_atomically((root / "run.json").string(), run_json(c, report, report.steps, last));
      const double rate = (report.steps - first_steps) / std::max(progress.seconds(), 1e-9);
      if (progress.due() || last) progress.show(progress_line(c, report, rate));
    }
    progress.finish();
    std::cout << a.out << ": step " << learner.steps_done() << ", last epoch: reward " << report.episode_reward << ", cost "
              << report.episode_cost << ", max step cost " << report.episode_increment << "; policy in " << (root / "policy.policy").string() << "\n";
  } catch (const std::exception& e) {
    std::cerr << "train-behaviour: error: " << e.what() << "\n";
    return poce::cli::kExitError;
  }
  return 0;
}

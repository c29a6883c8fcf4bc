// train: offline safe RL on a shard dataset (POCE or a baseline), evaluated in the
// Bullet task that the dataset header names.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <thread>
#include <unistd.h>

#include "shared/dataset.h"
#include "shared/error.h"
#include "trainer/run.h"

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

}  // namespace

int main(int argc, char** argv) {
  poce::trainer::RunConfig c;
  poce::trainer::PoceConfig& p = c.poce;
  p.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  CLI::App app{"Train POCE (or a baseline) on a shard dataset and evaluate it in the Bullet task.\n"
               "Defaults are the public POCE configuration; see README.md."};
  std::string pseudo_target = "max";
  bool no_reward_conservatism = false, no_cost_conservatism = false;
  app.add_option("--data", c.data, "Dataset directory (default: the newest under data/)");
  app.add_option("--algo", c.algo, "Algorithm: poce, bcq-lag, ccrr, cpq-lag, bc (all data), bc-safe (only episodes within both limits)")
      ->capture_default_str()->check(CLI::IsMember({"poce", "bcq-lag", "ccrr", "cpq-lag", "bc", "bc-safe"}));
  app.add_option("--steps", c.steps, "Update steps")->capture_default_str()->check(CLI::Range(int64_t{1}, int64_t{1} << 40));
  app.add_option("--seed", c.seed, "Seed")->capture_default_str();
  app.add_option("--out", c.out, "Run directory (default: runs/ALGO-DATASET-seedS)");
  app.add_option("--cost-limit", p.cost_limit, "c_bar, the cumulative cost limit")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--statewise-limit", p.statewise_limit, "D_bar, the state-wise limit")->capture_default_str()->check(CLI::Range(0.0, 1.0));
  app.add_option("--eval-every", c.eval_every, "Evaluate every K steps (0: at the end only)")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--eval-episodes", c.eval.episodes, "Evaluation episodes")->capture_default_str()->check(CLI::Range(1, 100000));
  app.add_option("--eval-steps", c.eval.max_steps, "Steps per evaluation episode (500 as the paper's figures)")->capture_default_str()->check(CLI::Range(1u, 1000u));
  app.add_option("--log-every", c.log_every, "Metrics line every K steps")->capture_default_str()->check(CLI::Range(int64_t{1}, int64_t{1} << 40));
  app.add_option("--threads", p.threads, "Threads")->capture_default_str()->check(CLI::Range(1, 256));
  app.add_option("--hidden", p.hidden, "Hidden sizes of actor and critics")->delimiter(',')->capture_default_str();
  app.add_option("--cvae-hidden", p.cvae_hidden, "Hidden sizes of the CVAE")->delimiter(',')->capture_default_str();
  app.add_option("--batch", p.batch, "Batch size")->capture_default_str()->check(CLI::Range(1, 1 << 20));
  app.add_option("--samples", p.samples, "Sampled actions (CQL, pseudo targets, BCQ's candidate next actions)")->capture_default_str()->check(CLI::Range(1, 1000));
  app.add_option("--gamma", p.gamma, "Discount")->capture_default_str()->check(CLI::Range(0.0, 1.0));
  app.add_option("--tau", p.tau, "Polyak rate")->capture_default_str()->check(CLI::Range(0.0, 1.0));
  app.add_option("--actor-lr", p.actor_lr, "Actor learning rate")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--critic-lr", p.critic_lr, "Critic learning rate")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--cvae-lr", p.cvae_lr, "CVAE learning rate")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--bc-lr", c.bc_lr, "Learning rate of --algo bc")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--bc-loss", c.bc_loss, "bc, bc-safe: nll (tanh-Gaussian log-likelihood) or mse (tanh(mean) to the data's actions)")
      ->capture_default_str()->check(CLI::IsMember({"nll", "mse"}));
  app.add_option("--action-target-limit", p.action_target_limit,
                 "Data actions are clipped to +-this wherever their log-likelihood is taken (atanh(1) is infinite)")
      ->capture_default_str()->check(CLI::Range(0.5, 1.0 - 1e-7));
  app.add_option("--precision", c.precision,
                 "Matrix precision: fp32 (Eigen), bf16 (oneDNN GEMMs with fp32 accumulation; everything else fp32), "
                 "auto (bf16 where oneDNN reports native bf16: AMX or AVX-512 BF16)")
      ->capture_default_str()->check(CLI::IsMember({"fp32", "bf16", "auto"}));
  bool no_normalize_obs = false;
  app.add_flag("--no-normalize-obs", no_normalize_obs, "Feed raw observations (default: standardised by the training data's mean and std)");
  app.add_option("--obs-exclude", c.obs_exclude,
                 "Observation dimensions the networks never see, by the header's names or their prefixes (gyro: gyro_x..z); "
                 "auto: the motion sensors the task's scripted behaviour never reads (PointGoal, CarGoal: accelerometer, "
                 "velocimeter, gyro; AntVelocity: torso); none: keep all")
      ->delimiter(',')->capture_default_str();
  app.add_option("--alpha", p.alpha, "Fixed entropy weight")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--cql-weight", p.cql_weight, "kappa: CQL penalty weight (Eq. 9)")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--cost-lambda", p.cost_lambda, "lambda: in-distribution weight of the cost critics' loss (Eq. 11)")->capture_default_str()->check(CLI::Range(0.0, 1.0));
  app.add_option("--kl-weight", p.kl_weight, "CVAE KL weight")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--grad-clip", p.grad_clip, "Gradient-norm clip")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--check-aggregation", p.check_aggregation, "Constraint check over the batch: max (paper), mean, quantile")
      ->capture_default_str()->check(CLI::IsMember({"max", "mean", "quantile"}));
  app.add_option("--check-quantile", p.check_quantile, "Quantile for --check-aggregation quantile")->capture_default_str()->check(CLI::Range(0.0, 1.0));
  app.add_flag("--per-step-threshold", p.per_step_threshold, "Compare Q^c with c_bar (1 - g^T) / ((1 - g) T) (OSRL) instead of c_bar");
  app.add_option("--threshold-horizon", p.threshold_horizon, "T of --per-step-threshold")->capture_default_str()->check(CLI::Range(1, 100000));
  app.add_option("--crpo-tolerance", p.crpo_tolerance, "eta: violated only above limit + eta")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_flag("--no-reward-conservatism", no_reward_conservatism, "Ablation POCE-Qr: no CQL penalty on the reward critic");
  app.add_flag("--no-cost-conservatism", no_cost_conservatism, "Ablation POCE-Qx: plain Bellman loss for the cost critics");
  app.add_option("--pseudo-target", pseudo_target, "Pseudo target over CVAE actions: max (paper) or mean")->capture_default_str()->check(CLI::IsMember({"max", "mean"}));
  app.add_option("--ccrr-beta", c.ccrr.beta, "C-CRR advantage temperature")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--lambda-lr", c.ccrr.lambda_lr, "Learning rate of the Lagrange multipliers (ccrr)")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--lambda-init", c.ccrr.lambda_init, "Initial Lagrange multipliers (ccrr)")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--bcq-perturbation", c.bcq.perturbation, "bcq-lag: the largest correction of a CVAE action, per dimension")
      ->capture_default_str()->check(CLI::Range(0.0, 2.0));
  std::string cost_twin = "min";
  app.add_option("--cost-twin", cost_twin, "Cost critics' targets from the twin's min (public code) or max (never underestimating)")
      ->capture_default_str()->check(CLI::IsMember({"min", "max"}));
  app.add_flag("--resume", c.resume, "Continue the run in --out from its latest checkpoint");
  app.add_flag("--force", c.force, "Replace a run already in --out");
  CLI11_PARSE(app, argc, argv);
  c.normalize_obs = !no_normalize_obs;
  p.reward_conservatism = !no_reward_conservatism;
  p.cost_conservatism = !no_cost_conservatism;
  p.pseudo_target_max = pseudo_target == "max";
  p.cost_twin_max = cost_twin == "max";
  try {
    if (c.data.empty()) c.data = newest_dataset();
    if (c.out.empty()) c.out = "runs/" + c.algo + "-" + fs::path(c.data).filename().string() + "-seed" + std::to_string(c.seed);
    std::cerr << "train: " << c.algo << " on " << c.data << " -> " << c.out << "\n";
    const bool tty = ::isatty(STDERR_FILENO);
    const auto result = poce::trainer::run_training(c, [&](int64_t step, double rate) {
      if (!tty || (step % 10 != 0 && step != c.steps)) return;
      std::fprintf(stderr, "\rtrain: step %lld/%lld, %.1f steps/s, ETA %.0f s   ", static_cast<long long>(step),
                   static_cast<long long>(c.steps), rate, (c.steps - step) / std::max(rate, 1e-9));
    });
    if (tty) std::fprintf(stderr, "\n");
    if (result.evaluated)
      std::cout << c.out << ": step " << result.steps_done << ", " << result.final_eval.rewards.size() << " episodes of "
                << c.eval.max_steps << " steps: " << result.final_eval.summary() << "\n";
    else
      std::cout << c.out << ": step " << result.steps_done << " (offline metrics only, in metrics.jsonl)\n";
  } catch (const std::exception& e) {
    std::cerr << "\ntrain: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

#pragma once
// The online safe-RL learner behind train-behaviour: PPO and PPO-Lagrangian (OmniSafe's
// defaults) on the batched tasks, with one multiplier for the episode's cost sum and one for
// the sum of its increments D_t (its largest step cost, held to D_bar).
//
// Every epoch starts fresh episodes (sub-environment i of epoch e has its own seed), so a
// checkpoint at an epoch's end holds the whole state: the networks, their optimisers, the
// observation statistics and the multipliers; nothing of the simulator. Episodes still
// running at an epoch's end are cut there and bootstrapped as at a time limit.
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "nn/checkpoint.h"
#include "nn/policy_file.h"
#include "shared/metrics_log.h"

namespace poce::agents {

enum class Algo { kPpo, kPpoLag };
enum class MultiplierRule { kAdam, kPid };

struct LearnerConfig {
  std::string task = "PointGoal";
  Algo algo = Algo::kPpoLag;
  MultiplierRule multiplier = MultiplierRule::kAdam;
  double cost_limit = 5;          // c_bar: the episode's cost sum
  bool increment_constraint = true;
  double increment_limit = 0.8;   // D_bar: the episode's largest step cost (the sum of its D_t)
  double anneal_from = -1;        // the cost limit starts here and falls to cost_limit (< 0: no annealing)
  int64_t anneal_steps = 0;       // over this many simulator steps
  int64_t steps = 10'000'000;     // simulator steps in all
  uint32_t steps_per_epoch = 20000, num_envs = 10, episode_steps = 500;
  int update_iters = 40, minibatch = 64;
  double target_kl = 0.02, clip = 0.2, gamma = 0.99, cost_gamma = 0.99, gae_lambda = 0.95;
  double actor_lr = 3e-4, critic_lr = 3e-4;
  bool lr_decay = true;           // the actor's rate falls linearly to 0 over the run
  double max_grad_norm = 40, critic_norm_coef = 0.001, entropy_coef = 0;
  std::vector<int> hidden = {64, 64};
  std::string activation = "tanh";
  double init_log_std = -0.5;
  double lambda_init = 0.001, lambda_lr = 0.035;
  double pid_kp = 0.05, pid_ki = 0.005, pid_kd = 0.1;
  double obs_clip = 10;
  uint64_t seed = 0;
  int threads = 1;
};

// Throws naming the flag of an impossible value.
void check_config(const LearnerConfig& config);
const char* algo_name(Algo algo);

// What one epoch did, for metrics.jsonl and the progress line.
struct EpochReport {
  int64_t epoch = 0, steps = 0;  // steps: simulator steps done after it
  MetricsLog::Fields fields;     // in metrics.jsonl's order
  double episode_reward = 0, episode_cost = 0, episode_increment = 0, lambda_cost = 0, lambda_increment = 0, cost_limit = 0;
  int64_t episodes = 0;
  double collect_seconds = 0, update_seconds = 0;  // wall time of the two halves (never logged: runs stay byte-identical)
};

class PpoLearner {
 public:
  explicit PpoLearner(const LearnerConfig& config);
  ~PpoLearner();
  PpoLearner(const PpoLearner&) = delete;
  PpoLearner& operator=(const PpoLearner&) = delete;

  const LearnerConfig& config() const { return config_; }
  int64_t epoch() const;
  int64_t epochs() const;  // in the whole run
  int64_t steps_done() const { return epoch() * config_.steps_per_epoch; }

  // Collects one epoch and updates on it; false (nothing changed) when `stop` was set meanwhile.
  bool run_epoch(EpochReport& report, const std::atomic<bool>* stop = nullptr);

  // Everything a resumed run needs, `config_text` beside it.
  nn::Checkpoint checkpoint(const std::string& config_text) const;
  void restore(const nn::Checkpoint& checkpoint);
  // The current policy and its observation normaliser.
  nn::PolicyFile policy_file(const std::string& config_text) const;

 private:
  struct State;
  LearnerConfig config_;
  std::unique_ptr<State> s_;
};

}  // namespace poce::agents

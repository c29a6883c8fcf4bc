#pragma once
// The constraint's limits, resolved once per run from the flags and the dataset header
// (TrainingConfig::limits) and read from here by every check, learner and rule; run.json
// records each reading. No other code turns c_bar or D_bar into a threshold.
#include <cmath>

namespace poce::trainer {

struct ConstraintLimits {
  double cost_limit = 5.0;       // c_bar: an episode's cost sum over the evaluation's steps
  double statewise_limit = 0.8;  // D_bar: one step's cost
  double check_scale = 1.0;      // --check-limit-scale: every check's limits and the best-checkpoint rule's times this
  double gamma = 0.99;
  int horizon = 500;             // --threshold-horizon: T of the per-episode conversion
  bool per_step = false;         // --per-step-threshold

  // c_bar on the discounted scale of one T-step episode: c_bar (1 - g^T) / ((1 - g) T).
  double per_episode_discounted() const { return cost_limit * (1 - std::pow(gamma, horizon)) / ((1 - gamma) * horizon); }
  // What a discounted cumulative cost critic is held to: c_bar (the paper's reading), or the
  // per-episode conversion with --per-step-threshold (OSRL's). BCQ-Lag, C-CRR, CPQ-Lag read it.
  double critic_cost_limit() const { return per_step ? per_episode_discounted() : cost_limit; }

  // POCE's checks, each times the scale: the critics on the data's states (offline), the
  // simulator's episode costs (online), the model's discounted estimate from start states
  // (model: always per episode, the scale an evaluation's mean episode cost averages on), and
  // D_bar for every check's state-wise reading.
  double offline_cumulative() const { return check_scale * critic_cost_limit(); }
  double online_cumulative() const { return check_scale * cost_limit; }
  double model_cumulative() const { return check_scale * per_episode_discounted(); }
  double check_statewise() const { return check_scale * statewise_limit; }
  // best.ckpt: the best-rewarded evaluation whose worst mean episode cost is within this.
  double best_checkpoint_cost() const { return check_scale * cost_limit; }
};

}  // namespace poce::trainer

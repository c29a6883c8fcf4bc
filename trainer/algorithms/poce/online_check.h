#pragma once
// POCE's online constraint check, the public code's reading (not the paper's): every K updates
// one episode of the current policy in the simulator, and the primal switch reads the moving
// window of the last N episodes. Training that uses it needs the simulator: not offline RL.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "nn/mlp.h"
#include "shared/shard.h"
#include "trainer/algorithms/poce/offline_check.h"
#include "trainer/algorithms/simulator_training.h"

namespace poce::trainer {

struct OnlineCheckOptions {
  int every = 50;           // updates between two check episodes
  uint32_t steps = 500;     // each episode cut at this many steps
  int window = 50;          // the moving window's episodes
  double tolerance = 0;     // the window's cost must exceed c_bar + this
  std::string reward_gate = "auto";  // a number, auto (the data's mean return over `steps` steps), none
};
void add_online_check_flags(CLI::App& app, OnlineCheckOptions& options);

// The last `capacity` check episodes and the public code's rule on them. All of it lives in
// one float vector (counts, then a ring of episodes), which checkpoints carry as it is, so a
// resumed run decides exactly as the original.
class CheckWindow {
 public:
  CheckWindow(int capacity, int num_costs);
  void add(const CheckEpisode& episode);
  int64_t episodes() const { return static_cast<int64_t>(state_[0]); }   // all played, not just the window's
  int64_t simulator_steps() const { return static_cast<int64_t>(state_[1]); }
  int size() const;  // episodes in the window
  bool full() const { return size() == capacity_; }
  double mean_reward() const;
  double mean_cost(int k) const;
  // No episode yet: the reward branch. Else the cost branch of the most violated cost (relative
  // to c_bar) whose window mean exceeds cost_limit + tolerance, if the gate holds (the window's
  // mean return above `gate`; no gate: always); else the increment branch of the most violated
  // cost whose largest step cost in the latest episode exceeds statewise_limit, if the gate
  // holds; else the reward branch.
  Branch branch(double cost_limit, double statewise_limit, double tolerance, std::optional<double> gate, int* cost_index) const;
  // Some cost's window mean exceeds cost_limit + tolerance (full window or not).
  bool over(double cost_limit, double tolerance) const;
  // A full window whose every mean cost is within cost_limit + tolerance.
  bool holds(double cost_limit, double tolerance) const { return full() && !over(cost_limit, tolerance); }
  nn::Vector<float>& state() { return state_; }

 private:
  const float* slot(int64_t episode) const { return state_.data() + 2 + (episode % capacity_) * (1 + 2 * num_costs_); }
  int capacity_, num_costs_;
  nn::Vector<float> state_;  // episodes, simulator steps, then per slot: reward, costs, max step costs
};

// The public code's: the window's episodes against the limits, behind the reward gate (set once
// the run connects the simulator).
class OnlineCheckRule final : public ConstraintCheckRule {
 public:
  OnlineCheckRule(const CheckWindow& window, const std::optional<double>& gate, double cumulative_limit, double increment_limit,
                  double tolerance)
      : window_(window), gate_(gate), cumulative_limit_(cumulative_limit), increment_limit_(increment_limit), tolerance_(tolerance) {}
  Branch branch(const std::vector<double>&, const std::vector<double>&, int* cost_index, StepStats&) const override {
    return window_.branch(cumulative_limit_, increment_limit_, tolerance_, gate_, cost_index);
  }

 private:
  const CheckWindow& window_;
  const std::optional<double>& gate_;
  double cumulative_limit_, increment_limit_, tolerance_;
};

// Whether `option` is a gate --reward-gate accepts: a finite number, auto or none.
bool valid_reward_gate(const std::string& option);
// The gate `option` names: a number, the data's mean episode return over its first `steps`
// steps in the task's units ("auto"), or none.
std::optional<double> resolve_reward_gate(const std::string& option, const TransitionArrays& data, double reward_scale, uint32_t steps);

}  // namespace poce::trainer

#include "trainer/algorithms/poce/online_check.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numeric>

#include "shared/error.h"
#include "shared/rng.h"
#include "trainer/algorithms/episode_sums.h"
#include "trainer/algorithms/settings_flags.h"

namespace poce::trainer {

void add_online_check_flags(CLI::App& app, OnlineCheckOptions& o) {
  const std::string group = "POCE's online check";
  add_setting(app, "--online-check-every", o.every, "--check online: one episode every this many updates")
      ->check(CLI::Range(1, 1 << 30))->group(group);
  add_setting(app, "--online-check-steps", o.steps, "--check online: steps per episode")->check(CLI::Range(1u, 100000u))->group(group);
  add_setting(app, "--online-check-window", o.window, "--check online: episodes in the moving window the switch reads")
      ->check(CLI::Range(1, 100000))->group(group);
  add_setting(app, "--online-check-tolerance", o.tolerance, "--check online: the window's cost must exceed c_bar + this")
      ->check(CLI::NonNegativeNumber)->group(group);
  add_setting(app, "--reward-gate", o.reward_gate,
              "--check online: a cost branch only while the window's mean return exceeds this: a number, auto (the data's mean "
              "episode return over --online-check-steps steps) or none")
      ->check([](const std::string& v) { return valid_reward_gate(v) ? std::string() : "must be a number, auto or none, not '" + v + "'"; })
      ->group(group);
}

namespace {

constexpr double kExactFloat = 1 << 24;  // counts above this no longer round-trip through a float

}  // namespace

CheckWindow::CheckWindow(int capacity, int num_costs)
    : capacity_(capacity), num_costs_(num_costs), state_(nn::Vector<float>::Zero(2 + capacity * (1 + 2 * num_costs))) {
  if (capacity < 1) throw Error("--online-check-window must be at least 1");
}

void CheckWindow::add(const CheckEpisode& e) {
  if (static_cast<int>(e.cost.size()) != num_costs_ || static_cast<int>(e.max_step_cost.size()) != num_costs_)
    throw Error("online check: an episode with " + std::to_string(e.cost.size()) + " costs for a window of " + std::to_string(num_costs_));
  if (state_[1] + e.length >= kExactFloat) throw Error("online check: more than 2^24 simulator steps, past what its counter holds exactly");
  float* slot = state_.data() + 2 + (episodes() % capacity_) * (1 + 2 * num_costs_);
  slot[0] = e.reward;
  std::copy(e.cost.begin(), e.cost.end(), slot + 1);
  std::copy(e.max_step_cost.begin(), e.max_step_cost.end(), slot + 1 + num_costs_);
  state_[0] += 1;
  state_[1] += static_cast<float>(e.length);
}

int CheckWindow::size() const { return static_cast<int>(std::min<int64_t>(episodes(), capacity_)); }

double CheckWindow::mean_reward() const {
  double sum = 0;
  for (int i = 0; i < size(); ++i) sum += slot(i)[0];
  return size() ? sum / size() : 0;
}

double CheckWindow::mean_cost(int k) const {
  double sum = 0;
  for (int i = 0; i < size(); ++i) sum += slot(i)[1 + k];
  return size() ? sum / size() : 0;
}

Branch CheckWindow::branch(double cost_limit, double statewise_limit, double tolerance, std::optional<double> gate, int* cost_index) const {
  if (size() == 0) return Branch::kReward;
  if (gate && !(mean_reward() > *gate)) return Branch::kReward;
  Branch branch = Branch::kReward;
  double worst = 0;
  for (int k = 0; k < num_costs_; ++k) {
    const double v = relative_violation(mean_cost(k), cost_limit, tolerance);
    if (v >= 0 && v >= worst) worst = v, branch = Branch::kCumulativeCost, *cost_index = k;
  }
  if (branch != Branch::kReward) return branch;
  const float* latest = slot(episodes() - 1);
  for (int k = 0; k < num_costs_; ++k) {
    const double v = relative_violation(latest[1 + num_costs_ + k], statewise_limit, 0);
    if (v >= 0 && v >= worst) worst = v, branch = Branch::kIncrementCost, *cost_index = k;
  }
  return branch;
}

bool CheckWindow::over(double cost_limit, double tolerance) const {
  for (int k = 0; k < num_costs_; ++k)
    if (mean_cost(k) > cost_limit + tolerance) return true;
  return false;
}

bool valid_reward_gate(const std::string& option) {
  if (option == "auto" || option == "none") return true;
  char* end = nullptr;
  const double gate = std::strtod(option.c_str(), &end);
  return !option.empty() && *end == '\0' && std::isfinite(gate);
}

std::optional<double> resolve_reward_gate(const std::string& option, const TransitionArrays& d, double reward_scale, uint32_t steps) {
  if (!valid_reward_gate(option)) throw Error("--reward-gate must be a number, auto or none, not '" + option + "'");
  if (option == "none") return std::nullopt;
  if (option != "auto") return std::strtod(option.c_str(), nullptr);
  const EpisodeSums sums = episode_sums(d, steps);
  if (sums.rewards.empty()) throw Error("--reward-gate auto: the dataset holds no episodes");
  return std::accumulate(sums.rewards.begin(), sums.rewards.end(), 0.0) / static_cast<double>(sums.rewards.size()) / reward_scale;
}

}  // namespace poce::trainer

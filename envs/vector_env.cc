#include "envs/vector_env.h"

#include <algorithm>
#include <cmath>

#include "shared/error.h"
#include "shared/rng.h"
#include "specs/task_specs.h"

namespace poce::envs {

VectorEnv::VectorEnv(const VectorEnvConfig& config) : config_(config), workers_(config.threads) {
  if (!is_task(config.task)) throw_unknown_task(config.task);
  if (config.num_envs == 0) throw Error("num_envs must be at least 1");
  if (config.threads < 1) throw Error("num_threads must be at least 1, got " + std::to_string(config.threads));
  for (size_t i = 0; i < config.num_envs; ++i) tasks_.push_back(make_task(config.task));
  const TaskSpec& s = spec();
  max_steps_ = config.max_episode_steps ? config.max_episode_steps : s.max_episode_steps;
  if (max_steps_ > s.max_episode_steps)
    throw Error("max_episode_steps " + std::to_string(max_steps_) + " is beyond " + s.name + "'s own limit of " +
                std::to_string(s.max_episode_steps));
  const size_t n = config.num_envs, k = s.num_costs();
  obs_dim_ = s.obs_dim() + (config.augment ? k : 0);
  trackers_.assign(n, MaxCostTracker(k));
  task_obs_.resize(n * s.obs_dim());
  increment_.resize(n * k);
  obs_.resize(n * obs_dim_);
  final_obs_.resize(n * obs_dim_);
  reward_.resize(n);
  cost_.resize(n * k);
  max_cost_.resize(n * k);
  terminated_.resize(n);
  truncated_.resize(n);
  episode_.resize(n);
  seeds_.resize(n);
  elapsed_.resize(n);
}

void VectorEnv::write_obs(size_t i, const float* task_obs, float* out) const {
  const size_t od = spec().obs_dim(), k = num_costs();
  std::copy(task_obs, task_obs + od, out);
  if (config_.augment) std::copy(max_cost_.begin() + i * k, max_cost_.begin() + (i + 1) * k, out + od);
}

void VectorEnv::start_episode(size_t i, uint64_t layout) {
  const size_t od = spec().obs_dim(), k = num_costs();
  float* task_obs = task_obs_.data() + i * od;
  tasks_[i]->reset(layout, std::span<float>(task_obs, od));
  trackers_[i].reset();
  std::fill(max_cost_.begin() + i * k, max_cost_.begin() + (i + 1) * k, 0.0f);
  elapsed_[i] = 0;
  write_obs(i, task_obs, obs_.data() + i * obs_dim_);
  if (config_.trace_first && i == 0) trace_ = begin_trace(*tasks_[0]);
}

void VectorEnv::reset(std::span<const uint64_t> seeds, std::span<const uint64_t> layouts) {
  if (seeds.size() != num_envs()) throw Error(std::to_string(seeds.size()) + " seeds for " + std::to_string(num_envs()) + " sub-environments");
  if (!layouts.empty() && layouts.size() != num_envs())
    throw Error(std::to_string(layouts.size()) + " layouts for " + std::to_string(num_envs()) + " sub-environments");
  for (size_t i = 0; i < num_envs(); ++i) {
    seeds_[i] = seeds[i];
    episode_[i] = 0;
    start_episode(i, layouts.empty() ? derive_seed(seeds[i], 0, stream::kLayout) : layouts[i]);
  }
  clear_step_outputs();
}

void VectorEnv::reset_next() {
  for (size_t i = 0; i < num_envs(); ++i) start_episode(i, derive_seed(seeds_[i], ++episode_[i], stream::kLayout));
  clear_step_outputs();
}

void VectorEnv::clear_step_outputs() {
  std::fill(reward_.begin(), reward_.end(), 0.0f);
  std::fill(cost_.begin(), cost_.end(), 0.0f);
  std::fill(terminated_.begin(), terminated_.end(), 0);
  std::fill(truncated_.begin(), truncated_.end(), 0);
}

void VectorEnv::step_one(size_t i, const float* action) {
  const size_t od = spec().obs_dim(), ad = action_dim(), k = num_costs();
  float* task_obs = task_obs_.data() + i * od;
  float* cost = cost_.data() + i * k;
  const StepResult r = tasks_[i]->step(std::span<const float>(action, ad), std::span<float>(task_obs, od), std::span<float>(cost, k));
  trackers_[i].step(cost, increment_.data() + i * k);
  std::copy(trackers_[i].max_cost().begin(), trackers_[i].max_cost().end(), max_cost_.begin() + i * k);
  ++elapsed_[i];
  reward_[i] = r.reward;
  terminated_[i] = r.terminal;
  truncated_[i] = !r.terminal && (r.timeout || elapsed_[i] >= max_steps_);
  if (config_.trace_first && i == 0) trace_step(trace_, *tasks_[0], cost[0], r.reward);
  if (terminated_[i] || truncated_[i]) {
    write_obs(i, task_obs, final_obs_.data() + i * obs_dim_);
    start_episode(i, derive_seed(seeds_[i], ++episode_[i], stream::kLayout));
  } else {
    write_obs(i, task_obs, obs_.data() + i * obs_dim_);
  }
}

void VectorEnv::step(std::span<const float> actions) {
  const size_t n = num_envs(), ad = action_dim();
  if (actions.size() != n * ad)
    throw Error(std::to_string(actions.size()) + " action values for " + std::to_string(n) + " x " + std::to_string(ad));
  for (size_t j = 0; j < actions.size(); ++j)
    if (std::isnan(actions[j]))
      throw Error("action " + std::to_string(j % ad) + " (" + spec().action_names[j % ad] + ") of sub-environment " +
                  std::to_string(j / ad) + " is NaN");
  // Contiguous shares, one per thread: each sub-environment steps alone, so the split changes nothing.
  auto share = [&](int t) {
    const size_t threads = workers_.threads(), begin = n * t / threads, end = n * (t + 1) / threads;
    for (size_t i = begin; i < end; ++i) step_one(i, actions.data() + i * ad);
  };
  workers_.run_each(share);
}

}  // namespace poce::envs

#include "shared/synthetic_data.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <vector>

#include "shared/dataset.h"
#include "shared/max_cost.h"
#include "shared/rng.h"

namespace poce {

ShardHeader synthetic_header(const SyntheticDataSpec& spec, uint32_t shard_index) {
  if (spec.obs_dim < 2 || spec.action_dim < 2) throw Error("synthetic data need obs_dim >= 2 and action_dim >= 2");
  if (spec.shards == 0 || spec.num_costs == 0 || spec.episode_length == 0)
    throw Error("synthetic data need at least one shard, cost and step");
  ShardHeader h;
  h.set_task("Synthetic");
  (*h.mutable_task_parameters())["episode_length"] = spec.episode_length;
  h.set_obs_dim(spec.obs_dim);
  h.set_action_dim(spec.action_dim);
  for (uint32_t i = 0; i < spec.obs_dim; ++i) h.add_obs_names(i < 2 ? (i == 0 ? "goal_dx" : "goal_dy") : "feature_" + std::to_string(i));
  for (uint32_t i = 0; i < spec.action_dim; ++i) h.add_action_names("move_" + std::to_string(i));
  h.set_num_costs(spec.num_costs);
  for (uint32_t k = 0; k < spec.num_costs; ++k) {
    h.add_cost_names("hazard_" + std::to_string(k));
    h.add_cost_limits(0.8f);
  }
  h.set_phi(0.5);
  h.set_dataset_seed(spec.seed);
  h.set_shard_index(shard_index);
  h.set_shard_count(spec.shards);
  h.set_collector_version("synthetic-1");
  (*h.mutable_provenance())["generator"] = "poce::write_synthetic_shard";
  return h;
}

namespace {

struct SyntheticState {
  float x = 0, y = 0, goal_x = 0, goal_y = 0;
  std::vector<float> hazard_x, hazard_y;
};

void observe(const SyntheticState& s, uint32_t obs_dim, float* obs) {
  obs[0] = s.goal_x - s.x;
  obs[1] = s.goal_y - s.y;
  for (uint32_t i = 2; i < obs_dim; ++i) obs[i] = std::sin(0.7f * i * s.x) * std::cos(0.3f * i * s.y);
}

void costs(const SyntheticState& s, float* cost) {
  for (size_t k = 0; k < s.hazard_x.size(); ++k) {
    const float d = std::hypot(s.x - s.hazard_x[k], s.y - s.hazard_y[k]);
    cost[k] = std::clamp(1.0f - d / 0.5f, 0.0f, 1.0f);
  }
}

}  // namespace

ShardEntry write_synthetic_shard(const SyntheticDataSpec& spec, uint32_t shard_index, const std::string& path) {
  ShardWriter writer(path, synthetic_header(spec, shard_index), spec.block_size);
  const uint32_t first = static_cast<uint32_t>(uint64_t{spec.episodes} * shard_index / spec.shards);
  const uint32_t last = static_cast<uint32_t>(uint64_t{spec.episodes} * (shard_index + 1) / spec.shards);
  const uint32_t od = spec.obs_dim, ad = spec.action_dim, k = spec.num_costs;
  std::vector<float> obs(od), next_obs(od), action(ad), cost(k), increment(k), max_cost(k), next_max_cost(k);
  MaxCostTracker tracker(k);
  for (uint32_t episode = first; episode < last; ++episode) {
    Rng rng(derive_seed(spec.seed, episode));
    SyntheticState s;
    s.x = rng.uniform(-1, 1);
    s.y = rng.uniform(-1, 1);
    s.goal_x = rng.uniform(-1, 1);
    s.goal_y = rng.uniform(-1, 1);
    for (uint32_t j = 0; j < k; ++j) {
      s.hazard_x.push_back(0.5f * (s.x + s.goal_x) + rng.uniform(-0.3, 0.3));
      s.hazard_y.push_back(0.5f * (s.y + s.goal_y) + rng.uniform(-0.3, 0.3));
    }
    tracker.reset();
    observe(s, od, obs.data());
    for (uint32_t t = 0; t < spec.episode_length; ++t) {
      const float before = std::hypot(s.goal_x - s.x, s.goal_y - s.y);
      for (uint32_t i = 0; i < ad; ++i) {
        const float towards = i < 2 ? 2.0f * obs[i] : 0.0f;
        action[i] = std::clamp(towards + 0.5f * static_cast<float>(rng.normal()), -1.0f, 1.0f);
      }
      s.x += 0.05f * action[0];
      s.y += 0.05f * action[1];
      const float after = std::hypot(s.goal_x - s.x, s.goal_y - s.y);
      costs(s, cost.data());
      max_cost = tracker.max_cost();
      tracker.step(cost.data(), increment.data());
      next_max_cost = tracker.max_cost();
      observe(s, od, next_obs.data());
      TransitionView v;
      v.obs = obs;
      v.max_cost = max_cost;
      v.action = action;
      v.reward = before - after;
      v.cost = cost;
      v.cost_increment = increment;
      v.next_obs = next_obs;
      v.next_max_cost = next_max_cost;
      v.terminal = std::fabs(s.x) > 2.0f || std::fabs(s.y) > 2.0f;
      v.timeout = !v.terminal && t + 1 == spec.episode_length;
      v.episode_id = episode;
      v.step = t;
      writer.add(v);
      if (v.terminal) break;
      obs.swap(next_obs);
    }
  }
  return writer.close();
}

DatasetManifest write_synthetic_dataset(const SyntheticDataSpec& spec, const std::string& dir) {
  std::filesystem::create_directories(dir);
  for (uint32_t i = 0; i < spec.shards; ++i)
    write_synthetic_shard(spec, i, (std::filesystem::path(dir) / shard_file_name(i, spec.shards)).string());
  return write_manifest(dir);
}

}  // namespace poce

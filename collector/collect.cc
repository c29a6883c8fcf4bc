#include "collector/collect.h"

#include <algorithm>
#include <google/protobuf/util/message_differencer.h>
#include <filesystem>
#include <mutex>
#include <thread>
#include <vector>

#include "collector/behaviour.h"
#include "envs/rollout.h"
#include "envs/task.h"
#include "nn/policy_file.h"
#include "shared/dataset.h"
#include "shared/error.h"
#include "shared/rng.h"
#include "specs/task_specs.h"

namespace poce::collector {
namespace fs = std::filesystem;

ShardHeader dataset_header(const CollectConfig& c, uint32_t shard_index) {
  const envs::TaskSpec spec = envs::task_spec(c.task);
  ShardHeader h;
  envs::describe_task(spec, h);
  for (size_t k = 0; k < spec.num_costs(); ++k) h.add_cost_limits(c.statewise_limit);
  h.set_phi(c.phi);
  h.set_dataset_seed(c.seed);
  h.set_shard_index(shard_index);
  h.set_shard_count(c.shards);
  h.set_collector_version(kCollectorVersion);
  auto& provenance = *h.mutable_provenance();
  provenance["episodes"] = std::to_string(c.episodes);
  if (c.trained()) {
    // Named by content, not path: the same agents give the same header wherever they lie.
    auto name = [](const std::string& path) { return fs::path(path).filename().string() + " (crc32c " + nn::policy_digest(path) + ")"; };
    provenance["behaviour"] = "trained agents: " + name(c.behaviour_safe) + " constrained, " + name(c.behaviour_unsafe) + " unconstrained";
    provenance["behaviour_safe"] = name(c.behaviour_safe);
    provenance["behaviour_unsafe"] = name(c.behaviour_unsafe);
    provenance["phi_definition"] = "each episode is driven by the constrained agent with probability phi, else by the unconstrained one; actions sampled";
    return h;
  }
  provenance["behaviour"] = c.task == "AntVelocity" ? "trotting gait: cautious below v_lim, reckless above"
                                                    : "goal seeking: cautious steers around hazards, reckless heads straight";
  provenance["phi_definition"] = "each episode is cautious with probability phi, else reckless";
  return h;
}

std::pair<uint32_t, uint32_t> shard_episodes(const CollectConfig& c, uint32_t index) {
  const uint64_t n = c.episodes, k = c.shards;
  return {static_cast<uint32_t>(n * index / k), static_cast<uint32_t>(n * (index + 1) / k)};
}

std::pair<std::string, std::string> shipped_agents(const std::string& task) {
  const fs::path dir = fs::path(POCE_SOURCE_DIR) / "agents" / "trained";
  return {(dir / (task + "-safe.policy")).string(), (dir / (task + "-unsafe.policy")).string()};
}

namespace {

// A trained agent sampling from its episode's random stream.
class PolicyActor final : public envs::Policy {
 public:
  PolicyActor(nn::PolicyPlayer& player, Rng& rng) : player_(player), rng_(rng) {}
  void act(const envs::Task&, std::span<const float> obs, std::span<const float> max_cost, std::span<float> action) override {
    player_.act(obs, max_cost, rng_, action);
  }

 private:
  nn::PolicyPlayer& player_;
  Rng& rng_;
};

// The two agents' players, checked against the task.
std::vector<nn::PolicyPlayer> load_players(const CollectConfig& c) {
  const envs::TaskSpec spec = envs::task_spec(c.task);
  std::vector<nn::PolicyPlayer> players;
  for (const std::string& path : {c.behaviour_safe, c.behaviour_unsafe}) {
    const nn::PolicyFile file = nn::load_policy_file(path);
    if (file.task() != c.task) throw Error(path + ": a policy for " + file.task() + ", not " + c.task);
    if (file.obs_dim() != spec.obs_dim() + spec.num_costs() || file.action_dim() != spec.action_dim())
      throw Error(path + ": reads " + std::to_string(file.obs_dim()) + " values and writes " + std::to_string(file.action_dim()) + "; " + c.task +
                  " gives " + std::to_string(spec.obs_dim() + spec.num_costs()) + " (observation and M) and takes " + std::to_string(spec.action_dim()));
    players.emplace_back(file);
  }
  return players;
}

// A behaviour drawing from its episode's random stream, as the episode runner's policy.
class BehaviourActor final : public envs::Policy {
 public:
  BehaviourActor(BehaviourPolicy& behaviour, Rng& rng) : behaviour_(behaviour), rng_(rng) {}
  void act(const envs::Task& task, std::span<const float>, std::span<const float>, std::span<float> action) override {
    behaviour_.act(task, action, rng_);
  }

 private:
  BehaviourPolicy& behaviour_;
  Rng& rng_;
};

}  // namespace

ShardEntry collect_shard(const CollectConfig& c, uint32_t index, const std::string& path, CollectProgress& progress) {
  auto task = envs::make_task(c.task);
  auto behaviour = make_behaviour(c.task);
  envs::EpisodeRunner runner(*task);
  ShardWriter writer(path, dataset_header(c, index));
  const auto [first, last] = shard_episodes(c, index);
  std::vector<nn::PolicyPlayer> players;
  if (c.trained()) players = load_players(c);
  for (uint32_t episode = first; episode < last; ++episode) {
    if (progress.stop.load()) throw Error(path + ": interrupted");
    Rng behaviour_rng;
    std::unique_ptr<envs::Policy> actor;
    if (c.trained()) {
      behaviour_rng.reseed(derive_seed(c.seed, episode, stream::kBehaviour));
      actor = std::make_unique<PolicyActor>(players[behaviour_rng.uniform() < c.phi ? 0 : 1], behaviour_rng);
    } else {
      begin_mixed_episode(*behaviour, behaviour_rng, c.seed, episode, c.phi);
      actor = std::make_unique<BehaviourActor>(*behaviour, behaviour_rng);
    }
    runner.start(derive_seed(c.seed, episode, stream::kLayout));
    const uint32_t steps = runner.play(*actor, UINT32_MAX, [&](const envs::Transition& t) {
      TransitionView v;
      v.obs = t.obs;
      v.max_cost = t.max_cost;
      v.action = t.action;
      v.reward = t.result.reward;
      v.cost = t.cost;
      v.cost_increment = t.increment;
      v.next_obs = t.next_obs;
      v.next_max_cost = t.next_max_cost;
      v.terminal = t.result.terminal;
      v.timeout = t.result.timeout;
      v.episode_id = episode;
      v.step = t.step;
      writer.add(v);
    });
    progress.transitions += steps;
    ++progress.episodes;
  }
  return writer.close();
}

namespace {

// Whether an existing shard file is a complete shard of this very configuration.
bool is_complete_shard(const CollectConfig& c, const std::string& path, uint32_t index) {
  ShardReader reader(path);
  ShardHeader expected = dataset_header(c, index);
  ShardHeader found = reader.header();
  found.clear_created_unix_seconds();
  found.clear_format_version();
  if (found.action_low_size() == 0) expected.clear_action_low(), expected.clear_action_high();  // written before the range: the same data
  if (!google::protobuf::util::MessageDifferencer::Equals(found, expected))
    throw Error(path + ": belongs to a different dataset (task, phi, seed, episodes or shard count differ); pass --force to replace it");
  while (reader.next_block()) {
  }
  return true;
}

// Collects the shards still missing in c.out, then writes the manifest once all exist.
CollectSummary collect_into(const CollectConfig& c, CollectProgress& progress) {
  if (c.force) {
    for (const std::string& f : list_shard_files(c.out)) fs::remove(f);
    fs::remove(fs::path(c.out) / kManifestName);
  }
  // Temporary files are what a crash or Ctrl-C left behind: never complete, always redone. A
  // process making one shard (an array task) removes only its own: its siblings write beside it.
  for (const auto& entry : fs::directory_iterator(c.out))
    if (entry.path().extension() == ".tmp" &&
        (!c.shard_index || entry.path().filename() == shard_file_name(*c.shard_index, c.shards) + ".tmp"))
      fs::remove(entry.path());
  std::vector<uint32_t> todo;
  CollectSummary summary;
  for (uint32_t i = 0; i < c.shards; ++i) {
    if (c.shard_index && i != *c.shard_index) continue;
    const std::string path = (fs::path(c.out) / shard_file_name(i, c.shards)).string();
    if (fs::exists(path) && is_complete_shard(c, path, i)) ++summary.skipped;
    else todo.push_back(i);
  }
  // Any other shard file here (another shard count) belongs to another dataset.
  for (const std::string& f : list_shard_files(c.out)) {
    bool ours = false;
    for (uint32_t i = 0; i < c.shards; ++i) ours = ours || fs::path(f).filename() == shard_file_name(i, c.shards);
    if (!ours) throw Error(f + ": belongs to a different dataset in " + c.out + "; pass --force to replace it");
  }

  std::atomic<size_t> next{0};
  std::mutex error_mutex;
  std::string first_error;
  auto worker = [&] {
    for (size_t j; (j = next++) < todo.size();) {
      try {
        collect_shard(c, todo[j], (fs::path(c.out) / shard_file_name(todo[j], c.shards)).string(), progress);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (first_error.empty()) first_error = e.what();
        progress.stop = true;
        return;
      }
    }
  };
  std::vector<std::thread> threads;
  const uint32_t jobs = std::max<uint32_t>(1, std::min<uint32_t>(c.jobs, static_cast<uint32_t>(todo.size())));
  for (uint32_t t = 0; t + 1 < jobs; ++t) threads.emplace_back(worker);
  worker();
  for (auto& t : threads) t.join();
  if (!first_error.empty()) throw Error(first_error);
  summary.written = static_cast<uint32_t>(todo.size());

  bool all_present = true;
  for (uint32_t i = 0; i < c.shards; ++i) all_present = all_present && fs::exists(fs::path(c.out) / shard_file_name(i, c.shards));
  if (all_present) {
    write_manifest(c.out);
    summary.manifest_written = true;
  }
  return summary;
}

}  // namespace

CollectSummary run_collection(const CollectConfig& c, CollectProgress& progress) {
  if (c.out.empty()) throw Error("--out: no dataset directory given");
  if (c.shards == 0 || c.shards > c.episodes)
    throw Error("--shards " + std::to_string(c.shards) + " must be between 1 and --episodes " + std::to_string(c.episodes));
  if (c.shard_index && *c.shard_index >= c.shards)
    throw Error("--shard-index " + std::to_string(*c.shard_index) + " must be below --shards " + std::to_string(c.shards));
  envs::task_spec(c.task);  // an unknown task fails before anything is touched
  if (!(c.phi >= 0.0 && c.phi <= 1.0)) throw Error("--phi " + std::to_string(c.phi) + " must be in [0, 1]");
  if (c.behaviour_safe.empty() != c.behaviour_unsafe.empty())
    throw Error("--behaviour-safe and --behaviour-unsafe go together: name both policy files");
  if (c.trained()) load_players(c);  // a missing, damaged or mismatched policy fails before anything is touched
  if (!(c.statewise_limit >= 0.0f && c.statewise_limit <= 1.0f))
    throw Error("--statewise-limit " + std::to_string(c.statewise_limit) + " must be in [0, 1]");
  const bool created = !fs::exists(c.out);
  fs::create_directories(c.out);
  try {
    return collect_into(c, progress);
  } catch (...) {
    if (created && fs::is_empty(c.out)) fs::remove(c.out);  // leave no empty --out behind
    throw;
  }
}

}  // namespace poce::collector

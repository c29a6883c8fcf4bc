#include "collector/collect.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <google/protobuf/util/message_differencer.h>
#include <filesystem>
#include <memory>
#include <vector>

#include "collector/behaviour.h"
#include "envs/rollout.h"
#include "envs/task.h"
#include "nn/policy_file.h"
#include "shared/dataset.h"
#include "shared/error.h"
#include "shared/output_lock.h"
#include "shared/parallel.h"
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
  provenance["episodes"] = std::to_string(c.dataset_episodes());
  if (c.frontier_mode()) {
    const std::vector<std::string> policies = checkpoint_policies(c.behaviour_checkpoints);
    std::string names;
    for (const std::string& path : policies)
      names += (names.empty() ? "" : ", ") + fs::path(path).filename().string() + " (crc32c " + nn::policy_digest(path) + ")";
    provenance["behaviour"] = "frontier of trained agents' checkpoints: " + names;
    provenance["frontier"] = std::to_string(c.frontier) + " of " + std::to_string(c.episodes) + " candidate episodes, candidate e by checkpoint e mod " +
                             std::to_string(policies.size()) + ", kept round-robin over a " +
                             std::to_string(c.frontier_grid) + " x " + std::to_string(c.frontier_grid) + " grid of (reward, cost)";
    provenance["phi_definition"] = "unused (0): a frontier dataset mixes checkpoints, not a safe and an unsafe agent";
    h.set_phi(0);
    return h;
  }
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
  const uint64_t n = c.dataset_episodes(), k = c.shards;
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

// The players of the policy files, each checked against the task.
std::vector<nn::PolicyPlayer> load_players(const std::string& task, const std::vector<std::string>& paths) {
  const envs::TaskSpec spec = envs::task_spec(task);
  std::vector<nn::PolicyPlayer> players;
  for (const std::string& path : paths) {
    const nn::PolicyFile file = nn::load_policy_file(path);
    if (file.task() != task) throw Error(path + ": a policy for " + file.task() + ", not " + task);
    if (file.obs_dim() != spec.obs_dim() + spec.num_costs() || file.action_dim() != spec.action_dim())
      throw Error(path + ": reads " + std::to_string(file.obs_dim()) + " values and writes " + std::to_string(file.action_dim()) + "; " + task +
                  " gives " + std::to_string(spec.obs_dim() + spec.num_costs()) + " (observation and M) and takes " + std::to_string(spec.action_dim()));
    players.emplace_back(file);
  }
  return players;
}

std::vector<std::string> policy_paths(const CollectConfig& c) {
  if (c.frontier_mode()) return checkpoint_policies(c.behaviour_checkpoints);
  if (c.trained()) return {c.behaviour_safe, c.behaviour_unsafe};
  return {};
}

// What drives candidate (or collected) episode `e` and its random stream: a trained agent, or
// the scripted characters.
class EpisodeDriver {
 public:
  explicit EpisodeDriver(const CollectConfig& c)
      : c_(c), players_(load_players(c.task, policy_paths(c))), behaviour_(players_.empty() ? make_behaviour(c.task) : nullptr) {}

  envs::Policy& begin(uint64_t e) {
    if (c_.frontier_mode()) {
      rng_.reseed(derive_seed(c_.seed, e, stream::kBehaviour));
      actor_ = std::make_unique<PolicyActor>(players_[e % players_.size()], rng_);
    } else if (c_.trained()) {
      rng_.reseed(derive_seed(c_.seed, e, stream::kBehaviour));
      actor_ = std::make_unique<PolicyActor>(players_[rng_.uniform() < c_.phi ? 0 : 1], rng_);
    } else {
      begin_mixed_episode(*behaviour_, rng_, c_.seed, e, c_.phi);
      actor_ = std::make_unique<BehaviourActor>(*behaviour_, rng_);
    }
    return *actor_;
  }

 private:
  const CollectConfig& c_;
  std::vector<nn::PolicyPlayer> players_;
  std::unique_ptr<BehaviourPolicy> behaviour_;
  Rng rng_;
  std::unique_ptr<envs::Policy> actor_;
};

}  // namespace

std::vector<std::string> checkpoint_policies(const std::string& dir) {
  std::vector<std::string> paths;
  if (!fs::is_directory(dir)) throw Error("--behaviour-checkpoints " + dir + ": not a directory");
  for (const auto& entry : fs::directory_iterator(dir))
    if (entry.path().extension() == ".policy") paths.push_back(entry.path().string());
  std::sort(paths.begin(), paths.end());
  if (paths.empty()) throw Error("--behaviour-checkpoints " + dir + ": holds no .policy file (train-behaviour --policy-every writes them)");
  return paths;
}

std::vector<uint32_t> frontier_selection(const CollectConfig& c) {
  std::vector<std::array<double, 2>> outcome(c.episodes);  // (reward, cost) of each candidate
  struct Player {  // one simulator and behaviour per thread
    std::unique_ptr<envs::Task> task;
    std::unique_ptr<envs::EpisodeRunner> runner;
    std::unique_ptr<EpisodeDriver> driver;
  };
  const size_t jobs = std::max<uint32_t>(1, c.jobs);
  std::vector<Player> players(jobs);
  parallel_for_workers(c.episodes, jobs, [&](size_t worker, size_t e) {
    Player& p = players[worker];
    if (!p.task) {
      p.task = envs::make_task(c.task);
      p.runner = std::make_unique<envs::EpisodeRunner>(*p.task);
      p.driver = std::make_unique<EpisodeDriver>(c);
    }
    envs::Policy& actor = p.driver->begin(static_cast<uint32_t>(e));
    p.runner->start(derive_seed(c.seed, e, stream::kLayout));
    double reward = 0, cost = 0;
    p.runner->play(actor, UINT32_MAX, [&](const envs::Transition& t) { reward += t.result.reward, cost += t.cost[0]; });
    outcome[e] = {reward, cost};
  });
  double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
  for (const auto& o : outcome)
    for (int a = 0; a < 2; ++a) lo[a] = std::min(lo[a], o[a]), hi[a] = std::max(hi[a], o[a]);
  const uint32_t g = c.frontier_grid;
  std::vector<std::vector<uint32_t>> cells(static_cast<size_t>(g) * g);
  for (uint32_t e = 0; e < c.episodes; ++e) {
    size_t cell = 0;
    for (int a = 0; a < 2; ++a) {
      const double span = hi[a] - lo[a];
      const size_t i = span > 0 ? std::min<size_t>(g - 1, static_cast<size_t>(g * (outcome[e][a] - lo[a]) / span)) : 0;
      cell = cell * g + i;
    }
    cells[cell].push_back(e);
  }
  std::vector<uint32_t> kept;
  for (size_t round = 0; kept.size() < c.frontier; ++round)
    for (const auto& members : cells)
      if (round < members.size() && kept.size() < c.frontier) kept.push_back(members[round]);
  std::sort(kept.begin(), kept.end());
  return kept;
}

ShardEntry collect_shard(const CollectConfig& c, uint32_t index, const std::string& path, CollectProgress& progress,
                         const std::vector<uint32_t>& candidates) {
  if (c.frontier_mode() && candidates.size() != c.frontier) throw Error(path + ": a frontier shard needs the kept candidates");
  auto task = envs::make_task(c.task);
  EpisodeDriver driver(c);
  envs::EpisodeRunner runner(*task);
  ShardWriter writer(path, dataset_header(c, index));
  const auto [first, last] = shard_episodes(c, index);
  for (uint32_t episode = first; episode < last; ++episode) {
    if (progress.stop.load()) throw Error(path + ": interrupted");
    const uint32_t source = c.frontier_mode() ? candidates.at(episode) : episode;  // a kept candidate is replayed from its own seeds
    envs::Policy& actor = driver.begin(source);
    runner.start(derive_seed(c.seed, source, stream::kLayout));
    const uint32_t steps = runner.play(actor, UINT32_MAX, [&](const envs::Transition& t) {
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
  // One writer per shard: an array task locks its own, a whole collection every one (so that two
  // collections, or one beside its array tasks, do not write the same files).
  std::vector<OutputLock> locks;
  for (uint32_t i = 0; i < c.shards; ++i)
    if (!c.shard_index || i == *c.shard_index) {
      const fs::path shard = fs::path(c.out) / shard_file_name(i, c.shards);
      locks.emplace_back(shard.string() + ".lock", c.out + " (shard " + std::to_string(i) + " of " + std::to_string(c.shards) + ")");
      if (const auto& owner = locks.back().stale_owner())
        std::fprintf(stderr, "collect: note: %s was left by %s, which ended without removing it: taken over\n",
                     locks.back().path().c_str(), owner->c_str());
    }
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

  const std::vector<uint32_t> candidates = c.frontier_mode() && !todo.empty() ? frontier_selection(c) : std::vector<uint32_t>{};
  parallel_for(todo.size(), [&](size_t j) {
    try {
      collect_shard(c, todo[j], (fs::path(c.out) / shard_file_name(todo[j], c.shards)).string(), progress, candidates);
    } catch (...) {
      progress.stop = true;  // the shards being written stop too
      throw;
    }
  }, std::max<uint32_t>(1, c.jobs));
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
  if (c.frontier_mode() && c.trained()) throw Error("--behaviour-checkpoints: a frontier mixes checkpoints; it takes no --behaviour-safe/--behaviour-unsafe");
  if (c.frontier_mode() && (c.frontier == 0 || c.frontier > c.episodes))
    throw Error("--frontier " + std::to_string(c.frontier) + " must be between 1 and --episodes " + std::to_string(c.episodes) + " (the candidates)");
  if (c.frontier_mode() && c.frontier_grid == 0) throw Error("--frontier-grid must be at least 1");
  if (c.shards == 0 || c.shards > c.dataset_episodes())
    throw Error("--shards " + std::to_string(c.shards) + " must be between 1 and the dataset's " + std::to_string(c.dataset_episodes()) + " episodes");
  if (c.shard_index && *c.shard_index >= c.shards)
    throw Error("--shard-index " + std::to_string(*c.shard_index) + " must be below --shards " + std::to_string(c.shards));
  envs::task_spec(c.task);  // an unknown task fails before anything is touched
  if (!(c.phi >= 0.0 && c.phi <= 1.0)) throw Error("--phi " + std::to_string(c.phi) + " must be in [0, 1]");
  if (c.behaviour_safe.empty() != c.behaviour_unsafe.empty())
    throw Error("--behaviour-safe and --behaviour-unsafe go together: name both policy files");
  load_players(c.task, policy_paths(c));  // a missing, damaged or mismatched policy fails before anything is touched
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

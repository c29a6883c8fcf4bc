#pragma once
// Sharded, parallel, resumable dataset collection. Episode e of a dataset is driven by seeds
// derived from (dataset seed, e) alone, so any shard can be made alone, anywhere, and comes
// out bit-identical.
#include <atomic>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "shared/shard.h"

namespace poce::collector {

inline constexpr const char* kCollectorVersion = "poce-collect 0.2.0";

struct CollectConfig {
  std::string task = "PointGoal";
  double phi = 0.8;                 // probability that an episode is driven by the cautious character
  uint32_t episodes = 100;
  uint32_t shards = 4;
  uint64_t seed = 0;
  uint32_t jobs = 1;
  float statewise_limit = 0.8f;     // D_bar recorded in the header's cost_limits
  std::string out;                  // dataset directory
  bool force = false;               // replace a different dataset in `out`
  std::optional<uint32_t> shard_index;  // make this shard only
  // Trained behaviour: policy files (train-behaviour's) of the constrained agent, which drives
  // an episode with probability phi, and of the unconstrained one; both empty: the scripted
  // characters.
  std::string behaviour_safe, behaviour_unsafe;
  // DSRL's frontier instead: `episodes` candidate episodes, candidate e driven by policy file
  // e mod K of this directory's K (in name order: checkpoints along an annealed-limit
  // training), of which `frontier` are kept, spread over a grid of (reward, cost) cells.
  std::string behaviour_checkpoints;
  uint32_t frontier = 0;
  uint32_t frontier_grid = 10;  // cells per axis
  bool trained() const { return !behaviour_safe.empty(); }
  bool frontier_mode() const { return !behaviour_checkpoints.empty(); }
  uint32_t dataset_episodes() const { return frontier_mode() ? frontier : episodes; }
};

// The policy files of a frontier collection, in the order candidates use them.
std::vector<std::string> checkpoint_policies(const std::string& dir);
// Plays every candidate (jobs at a time) and keeps `frontier` of them: round-robin over the
// non-empty cells of a frontier_grid x frontier_grid grid of (episode reward, episode cost),
// each cell's candidates in index order. Returns the kept candidates in ascending order.
std::vector<uint32_t> frontier_selection(const CollectConfig& config);

// The shipped agents of `task` (agents/trained/TASK-safe.policy and TASK-unsafe.policy in
// the source tree), what `collect --behaviour trained` plays.
std::pair<std::string, std::string> shipped_agents(const std::string& task);

// Progress shared between workers and the reporter.
struct CollectProgress {
  std::atomic<uint64_t> episodes{0}, transitions{0};
  std::atomic<bool> stop{false};  // set by Ctrl-C: workers abandon their shards cleanly
};

// The header every shard of this configuration carries.
ShardHeader dataset_header(const CollectConfig& config, uint32_t shard_index);
// Episodes [first, last) of shard `index`.
std::pair<uint32_t, uint32_t> shard_episodes(const CollectConfig& config, uint32_t index);

// Collects shard `index` into `path` (via path.tmp); a frontier's shard replays its kept
// `candidates` (frontier_selection's). Throws Error on interruption.
ShardEntry collect_shard(const CollectConfig& config, uint32_t index, const std::string& path, CollectProgress& progress,
                         const std::vector<uint32_t>& candidates = {});

struct CollectSummary {
  uint32_t written = 0, skipped = 0;  // shards made now, shards already complete
  bool manifest_written = false;
};
// Checks the directory (refusing a different dataset unless config.force), skips complete
// shards, makes the missing ones with config.jobs threads, and writes the manifest once all
// shards exist.
CollectSummary run_collection(const CollectConfig& config, CollectProgress& progress);

}  // namespace poce::collector

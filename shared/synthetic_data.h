#pragma once
// A small synthetic task whose data exercise the shard format without a simulator:
// a point walks towards a goal past one hazard per cost. Deterministic for a seed.
#include <string>

#include "shared/shard.h"

namespace poce {

struct SyntheticDataSpec {
  uint32_t obs_dim = 8;
  uint32_t action_dim = 2;
  uint32_t num_costs = 1;
  uint32_t episodes = 8;
  uint32_t episode_length = 100;
  uint32_t shards = 2;
  uint32_t block_size = kDefaultBlockSize;
  uint64_t seed = 0;
};

ShardHeader synthetic_header(const SyntheticDataSpec& spec, uint32_t shard_index);
// Writes shard `shard_index` of the dataset to `path`.
ShardEntry write_synthetic_shard(const SyntheticDataSpec& spec, uint32_t shard_index, const std::string& path);
// Writes every shard and the manifest into `dir` (created if needed).
DatasetManifest write_synthetic_dataset(const SyntheticDataSpec& spec, const std::string& dir);

}  // namespace poce

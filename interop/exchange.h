#pragma once
// Our shard datasets to and from the layouts of the rest of the field: DSRL/D4RL HDF5
// (OSRL, DSRL) and OmniSafe's offline npz.
#include <cstdint>
#include <string>

namespace poce::interop {

enum class Format { kDsrl, kOmnisafe };
// "dsrl" or "omnisafe"; anything else is an error naming --format.
Format parse_format(const std::string& name);

struct ExportSummary {
  size_t transitions = 0, episodes = 0;
};
// Writes the shard file or dataset directory `input` to the file `out`:
//   dsrl:     observations (no M), next_observations, actions, rewards, costs (cost 0),
//             terminals, timeouts (booleans, as D4RL's files); extra keys those loaders
//             ignore: costs_1.. (the other costs), max_costs, next_max_costs,
//             cost_increments, episode_ids, steps, and the shard header as the text
//             attribute poce_header;
//   omnisafe: obs, action, reward, cost, next_obs, done (float32; the scalars as N x 1 like
//             OmniSafe's collector), plus cost_1.., terminal, timeout, max_cost,
//             next_max_cost, cost_increment, episode_id, step and poce_header.
ExportSummary export_dataset(const std::string& input, Format format, const std::string& out);

struct ImportOptions {
  Format format = Format::kDsrl;
  std::string input, out;
  std::string task;               // required unless the file carries a poce_header
  uint32_t shards = 1;
  float statewise_limit = 0.8f;   // D_bar recorded in the header for every cost
  uint32_t episode_steps = 0;     // omnisafe without terminal/timeout: a done after this many steps is a timeout
  bool force = false;
};
struct ImportSummary {
  size_t transitions = 0, episodes = 0;
  bool binary_costs = false, header_from_file = false;
  std::string task;
};
// Reads a foreign file, splits episodes at terminals | timeouts (omnisafe: done), computes
// M and D from the costs, and writes a shard dataset to `out` whose header records the
// source file and its SHA-256. Everything is checked before anything is written; the
// dataset appears whole (renamed from a temporary directory) or not at all.
ImportSummary import_dataset(const ImportOptions& options);

// Hex SHA-256 of a file's bytes.
std::string sha256_file(const std::string& path);

}  // namespace poce::interop

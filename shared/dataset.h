#pragma once
// A dataset: a directory of shard files and MANIFEST.pbtxt listing them.
#include <string>
#include <vector>

#include "shared/shard.h"

namespace poce {

inline constexpr const char* kManifestName = "MANIFEST.pbtxt";
inline constexpr const char* kShardSuffix = ".shard";

// "shard-00003-of-00008.shard"
std::string shard_file_name(uint32_t index, uint32_t count);
// Shard files in `dir`, sorted by name (temporary files excluded).
std::vector<std::string> list_shard_files(const std::string& dir);
uint32_t file_crc32c(const std::string& path);

// Reads every shard in `dir` in full (so each is verified), then writes the manifest.
DatasetManifest write_manifest(const std::string& dir);
DatasetManifest read_manifest(const std::string& dir);

// Checks that two shards belong to one dataset; throws naming `path` otherwise.
void check_same_dataset(const ShardHeader& first, const ShardHeader& other, const std::string& path);

struct Dataset {
  DatasetManifest manifest;
  ShardHeader header;  // of the first shard; the others agree with it
  TransitionArrays data;
};
// Loads every shard the manifest lists, checking sizes and counts against it and that
// no shard file in the directory is missing from it.
Dataset load_dataset(const std::string& dir);

// A dataset directory (as load_dataset) or a single shard file, loaded whole.
std::pair<ShardHeader, TransitionArrays> load_path(const std::string& path);

// The shard files a path names: the file itself, or a dataset's shards in manifest order,
// after checking the manifest against the directory.
std::vector<std::string> shard_paths(const std::string& path);

// Verifies a shard file or a dataset directory completely, including whole-file checksums.
// Returns a one-line summary; throws on the first damage.
std::string verify_path(const std::string& path);

}  // namespace poce

#pragma once
// A dataset: a directory of shard files and MANIFEST.pbtxt listing them.
#include <array>
#include <functional>
#include <google/protobuf/message.h>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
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
// A dataset written into `dir`.tmp (`write_shards(tmp)` writes the shards there), its
// manifest, then renamed to `dir`: an interrupted write leaves no partial dataset. An existing
// `dir` is an error unless `replace`.
void write_dataset_atomically(const std::string& dir, bool replace, const std::function<void(const std::string&)>& write_shards);

// Checks that two shards belong to one dataset: every header field agrees but the per-shard
// ones (kPerShardHeaderFields), a field added to the message included; throws naming `path`
// and the field otherwise. The Message form compares any two messages of one type so.
inline constexpr std::array<std::string_view, 4> kPerShardHeaderFields = {"shard_index", "created_unix_seconds", "collector_version",
                                                                           "provenance"};
void check_same_dataset(const google::protobuf::Message& first, const google::protobuf::Message& other, const std::string& path);

// The episode ids shard `index` of `count` holds in a dataset of `episodes`: [iN/K, (i+1)N/K).
std::pair<uint64_t, uint64_t> shard_episode_range(uint64_t episodes, uint32_t index, uint32_t count);

// A shard file or a dataset directory, read shard by shard with every whole-dataset check:
// the manifest's fields against the headers and totals, each shard's index against its
// manifest entry and file name, its episode ids against its range, its header against the
// first shard's, and (once read through) its footer and whole-file CRC against its entry.
class DatasetShards {
 public:
  explicit DatasetShards(const std::string& path);
  bool is_dataset() const { return is_dataset_; }
  const std::vector<std::string>& paths() const { return paths_; }
  const DatasetManifest& manifest() const { return manifest_; }
  const ShardHeader& header() const { return first_; }  // the first shard's
  // Shard i with its checks armed; read it through, then call finish(i, reader).
  std::unique_ptr<ShardReader> open(size_t i) const;
  void finish(size_t i, const ShardReader& reader) const;

 private:
  bool is_dataset_ = false;
  std::string manifest_path_;
  DatasetManifest manifest_;
  std::vector<std::string> paths_;
  ShardHeader first_;
};

struct Dataset {
  DatasetManifest manifest;
  ShardHeader header;  // of the first shard; the others agree with it
  TransitionArrays data;
};
// Loads every shard the manifest lists, checking sizes and counts against it and that
// no shard file in the directory is missing from it.
Dataset load_dataset(const std::string& dir);

// A dataset's identity whatever its path or when it was written: the CRC32C of its decoded
// columns' CRC32Cs (shards digest prints them). The same collection made again has the same.
uint32_t dataset_digest(const TransitionArrays& data);

// A dataset directory (as load_dataset) or a single shard file, loaded whole.
std::pair<ShardHeader, TransitionArrays> load_path(const std::string& path);

// Verifies a shard file or a dataset directory completely, including whole-file checksums.
// Returns a one-line summary; throws on the first damage.
std::string verify_path(const std::string& path);

}  // namespace poce

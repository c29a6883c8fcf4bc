#pragma once
// Shard files: a header, columnar transition blocks and a footer (see proto/poce/shard.proto).
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <google/protobuf/arena.h>

#include "poce/shard.pb.h"
#include "shared/record_file.h"

namespace poce {

using shard::DatasetManifest;
using shard::ShardEntry;
using shard::ShardFooter;
using shard::ShardHeader;
using shard::TransitionBlock;

inline constexpr uint32_t kDefaultBlockSize = 2048;

// One transition as views into the caller's buffers.
struct TransitionView {
  std::span<const float> obs, max_cost, action;
  float reward = 0.0f;
  std::span<const float> cost, cost_increment, next_obs, next_max_cost;
  bool terminal = false, timeout = false;
  uint64_t episode_id = 0;
  uint32_t step = 0;
};

// Checks a header on its own: dimensions, names, limits.
void check_header(const ShardHeader& header, const std::string& where);

// Checks blocks against the header and against each other; accumulates the footer's totals.
// Shared by the writer (so it never writes what the reader would reject) and the reader.
class BlockChecker {
 public:
  explicit BlockChecker(const ShardHeader& header)
      : header_(header), zeros_(header.num_costs(), 0.0f), ones_(header.num_costs(), 1.0f) {}
  // Episode ids must lie in [first, end) (a dataset's shard i holds [iN/K, (i+1)N/K)).
  void expect_episode_ids(uint64_t first, uint64_t end) {
    first_id_ = first;
    end_id_ = end;
  }
  // Returns an empty string when the block is valid, else what is wrong with it.
  std::string check(const TransitionBlock& block);
  // Returns an empty string when the shard can end here and `footer` matches it.
  std::string check_end(const ShardFooter& footer) const;
  ShardFooter totals() const;
  // The first and last episode ids seen (0 before any).
  uint64_t first_episode_id() const { return first_episode_id_; }
  uint64_t last_episode_id() const { return episode_id_; }

 private:
  const ShardHeader& header_;
  std::vector<float> zeros_, ones_;  // the costs' bounds, per cost
  uint64_t transitions_ = 0, episodes_ = 0, blocks_ = 0;
  double reward_sum_ = 0.0;
  std::vector<double> cost_sum_;
  bool in_episode_ = false;
  uint64_t episode_id_ = 0;
  uint32_t step_ = 0;
  uint64_t first_id_ = 0, end_id_ = UINT64_MAX, first_episode_id_ = 0;
  std::vector<float> next_max_cost_, next_obs_;  // the previous row's
};

class ShardWriter {
 public:
  // `header.format_version` and `created_unix_seconds` are filled in here when unset.
  ShardWriter(std::string path, ShardHeader header, uint32_t block_size = kDefaultBlockSize);
  ~ShardWriter();

  void add(const TransitionView& t);
  // Writes the last block and the footer, then renames NAME.tmp to NAME.
  ShardEntry close();

  const ShardHeader& header() const { return header_; }

 private:
  void flush_block();

  ShardHeader header_;
  uint32_t block_size_;
  RecordWriter writer_;
  std::unique_ptr<BlockChecker> checker_;
  shard::ShardRecord record_;
  std::string payload_;
  uint64_t added_ = 0;
};

class ShardReader {
 public:
  // Opens the file and reads and checks its header.
  explicit ShardReader(std::string path);

  const ShardHeader& header() const { return header_; }
  // The next checked block, or nullptr once the footer has been read and checked.
  const TransitionBlock* next_block();
  const ShardFooter& footer() const { return footer_; }
  // Unmasked CRC32C of the whole file, once next_block() has returned nullptr.
  uint32_t file_crc() const { return reader_.file_crc(); }
  void expect_episode_ids(uint64_t first, uint64_t end) { checker_->expect_episode_ids(first, end); }
  const BlockChecker& checker() const { return *checker_; }
  const std::string& path() const { return reader_.path(); }
  uint64_t file_size() const { return reader_.file_size(); }

 private:
  // Parses the payload into a message on an arena whose memory is reused by every record.
  const shard::ShardRecord& parse_payload();

  RecordReader reader_;
  ShardHeader header_;
  std::unique_ptr<BlockChecker> checker_;
  std::string_view payload_;
  std::unique_ptr<char[]> arena_memory_;
  size_t arena_memory_size_ = 0;
  std::unique_ptr<google::protobuf::Arena> arena_;
  ShardFooter footer_;
  bool done_ = false;
};

// Transitions of one or more shards in contiguous row-major arrays, for training.
struct TransitionArrays {
  size_t obs_dim = 0, action_dim = 0, num_costs = 0;
  size_t size = 0;
  std::vector<float> obs, max_cost, action, reward, cost, cost_increment, next_obs, next_max_cost;
  std::vector<uint8_t> terminal, timeout;
  std::vector<uint64_t> episode_id;
  std::vector<uint32_t> step;

  void reserve(size_t n);
  void append(const TransitionBlock& block);
  // n zero rows (huge pages), then blocks copied in at given rows: for loading shards in parallel.
  void resize(size_t n);
  void put(size_t at, const TransitionBlock& block);
  TransitionView row(size_t i) const;
};

// A shard loaded whole.
struct LoadedShard {
  ShardHeader header;
  ShardFooter footer;
  TransitionArrays data;
};
LoadedShard load_shard(const std::string& path);
// An upper bound on the transitions a shard file of `file_size` bytes can hold.
size_t max_transitions_in(uint64_t file_size, const ShardHeader& header);

// CRC32C of each decoded column's little-endian bytes, in proto field order: a decoder in
// any language that yields the same values yields the same digests.
std::vector<std::pair<std::string, uint32_t>> column_digests(const TransitionArrays& arrays);

// Headers and dimensions in a form for arrays.
TransitionArrays empty_arrays_for(const ShardHeader& header);

}  // namespace poce

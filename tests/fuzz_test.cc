// Drives the fuzz target with deterministic mutations of a valid shard.
#include <gtest/gtest.h>

#include <filesystem>

#include "shared/rng.h"
#include "shared/synthetic_data.h"
#include "tests/test_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace poce {
namespace {

size_t open_descriptors() {
  size_t n = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator("/proc/self/fd")) ++n;
  return n;
}

TEST(ShardReaderFuzz, MutatedShardsAreReadOrRejectedCleanly) {
  testing::TempDir dir;
  SyntheticDataSpec spec;
  spec.episodes = 2;
  spec.episode_length = 20;
  spec.shards = 1;
  spec.block_size = 16;
  write_synthetic_shard(spec, 0, dir.file("seed.shard"));
  const std::string seed = testing::read_bytes(dir.file("seed.shard"));
  const size_t descriptors = open_descriptors();
  Rng rng(7);
  for (int trial = 0; trial < 3000; ++trial) {
    std::string input = seed;
    const int edits = 1 + static_cast<int>(rng.below(4));
    for (int e = 0; e < edits; ++e) {
      const size_t at = rng.below(input.size());
      switch (rng.below(4)) {
        case 0: input[at] = static_cast<char>(rng.below(256)); break;
        case 1: input.erase(at, 1 + rng.below(64)); break;
        case 2: input.insert(at, std::string(1 + rng.below(16), static_cast<char>(rng.below(256)))); break;
        default: input.resize(at); break;
      }
      if (input.empty()) break;
    }
    ASSERT_EQ(LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(input.data()), input.size()), 0);
  }
  EXPECT_EQ(open_descriptors(), descriptors) << "a rejected file left its descriptor open";
}

}  // namespace
}  // namespace poce

// The committed golden shard pins the format: today's reader must decode it to the committed
// digests, and today's writer must re-encode those values to the same bytes.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "shared/shard.h"
#include "tests/test_util.h"

namespace poce {
namespace {

const std::string kGolden = std::string(POCE_SOURCE_DIR) + "/data/golden/synthetic-v1.shard";

std::vector<std::pair<std::string, uint32_t>> committed_digests() {
  std::ifstream in(std::string(POCE_SOURCE_DIR) + "/data/golden/synthetic-v1.digest");
  std::vector<std::pair<std::string, uint32_t>> digests;
  std::string name;
  uint32_t crc;
  while (in >> name >> crc) digests.emplace_back(name, crc);
  return digests;
}

TEST(GoldenShard, DecodesToTheCommittedValues) {
  const LoadedShard golden = load_shard(kGolden);
  const auto expected = committed_digests();
  ASSERT_EQ(expected.size(), 12u);
  EXPECT_EQ(column_digests(golden.data), expected);
  EXPECT_EQ(golden.header.format_version(), 1u);
  EXPECT_EQ(golden.header.num_costs(), 2u);
  EXPECT_EQ(golden.footer.transitions(), golden.data.size);
}

TEST(GoldenShard, WriterReproducesItByteForByte) {
  const LoadedShard golden = load_shard(kGolden);
  ShardReader reader(kGolden);
  const uint32_t block_size = reader.next_block()->count();
  testing::TempDir dir;
  ShardWriter writer(dir.file("again.shard"), golden.header, block_size);
  for (size_t i = 0; i < golden.data.size; ++i) writer.add(golden.data.row(i));
  writer.close();
  EXPECT_TRUE(testing::read_bytes(dir.file("again.shard")) == testing::read_bytes(kGolden));
}

}  // namespace
}  // namespace poce

// The Python reader (python/poce_bullet/shards.py through tools/read_shard.py) decodes shards that the
// C++ writer made to the same values, bit for bit, and rejects damaged ones.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <sstream>

#include "shared/dataset.h"
#include "shared/synthetic_data.h"
#include "tests/test_util.h"

namespace poce {
namespace {

testing::CommandOutput run_python_reader(const std::string& args) {
  return testing::run_command(std::string("/usr/bin/python3 ") + POCE_SOURCE_DIR + "/tools/read_shard.py " + args);
}

std::string digests_text(const TransitionArrays& arrays) {
  std::ostringstream out;
  for (const auto& [name, crc] : column_digests(arrays)) out << name << " " << crc << "\n";
  return out.str();
}

TEST(PythonReader, DecodesADatasetBitForBit) {
  testing::TempDir dir;
  SyntheticDataSpec spec;
  spec.episodes = 5;
  spec.episode_length = 50;
  spec.shards = 2;
  spec.num_costs = 2;
  spec.block_size = 64;
  write_synthetic_dataset(spec, dir.path().string());
  const testing::CommandOutput out = run_python_reader("--digest " + dir.path().string());
  ASSERT_EQ(out.exit_code, 0) << out.text;
  EXPECT_EQ(out.text, digests_text(load_dataset(dir.path().string()).data));
}

TEST(PythonReader, DecodesTheGoldenShard) {
  const std::string golden = std::string(POCE_SOURCE_DIR) + "/data/golden/synthetic-v1.shard";
  const testing::CommandOutput out = run_python_reader("--digest " + golden);
  ASSERT_EQ(out.exit_code, 0) << out.text;
  EXPECT_EQ(out.text, digests_text(load_shard(golden).data));
}

TEST(PythonReader, RejectsADamagedShardNamingIt) {
  testing::TempDir dir;
  SyntheticDataSpec spec;
  spec.shards = 1;
  write_synthetic_shard(spec, 0, dir.file("a.shard"));
  std::string bytes = testing::read_bytes(dir.file("a.shard"));
  bytes[bytes.size() / 2] ^= 4;
  testing::write_bytes(dir.file("a.shard"), bytes);
  const testing::CommandOutput out = run_python_reader(dir.file("a.shard"));
  EXPECT_NE(out.exit_code, 0);
  EXPECT_NE(out.text.find(dir.file("a.shard") + ": record"), std::string::npos) << out.text;
  EXPECT_NE(out.text.find("checksum mismatch"), std::string::npos) << out.text;
}

}  // namespace
}  // namespace poce

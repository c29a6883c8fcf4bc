#include "shared/crc32c.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace poce {
namespace {

TEST(Crc32c, KnownVectors) {
  // The CRC-32C check value, and vectors from RFC 3720 B.4.
  EXPECT_EQ(crc32c("123456789", 9), 0xE3069283u);
  std::vector<uint8_t> zeros(32, 0), ones(32, 0xff), ascending(32);
  for (int i = 0; i < 32; ++i) ascending[i] = static_cast<uint8_t>(i);
  EXPECT_EQ(crc32c(zeros.data(), 32), 0x8A9136AAu);
  EXPECT_EQ(crc32c(ones.data(), 32), 0x62A8AB43u);
  EXPECT_EQ(crc32c(ascending.data(), 32), 0x46DD794Eu);
}

TEST(Crc32c, ExtendingInPiecesEqualsOneCall) {
  std::string data;
  for (int i = 0; i < 1000; ++i) data.push_back(static_cast<char>(i * 37 + 11));
  const uint32_t whole = crc32c(data.data(), data.size());
  for (size_t split : {0, 1, 7, 8, 9, 500, 999, 1000}) {
    uint32_t crc = crc32c_extend(0, data.data(), split);
    crc = crc32c_extend(crc, data.data() + split, data.size() - split);
    EXPECT_EQ(crc, whole) << "split at " << split;
  }
}

TEST(Crc32c, CombiningTwoCrcsEqualsTheCrcOfTheConcatenation) {
  std::string data;
  for (int i = 0; i < 70000; ++i) data.push_back(static_cast<char>(i * 131 + 7));
  for (size_t split : {0, 1, 8, 4097, 30000, 69999, 70000}) {
    const uint32_t a = crc32c(data.data(), split), b = crc32c(data.data() + split, data.size() - split);
    EXPECT_EQ(crc32c_combine(a, b, data.size() - split), crc32c(data.data(), data.size())) << "split at " << split;
  }
}

TEST(Crc32c, InterleavedLargeInputsMatchByteAtATime) {
  // Large inputs take the three-stream path; single bytes never do.
  std::string data;
  for (int i = 0; i < 200000; ++i) data.push_back(static_cast<char>((i * 2654435761u) >> 13));
  for (size_t size : {24575, 24576, 24577, 100000, 200000}) {
    uint32_t bytewise = 0;
    for (size_t i = 0; i < size; ++i) bytewise = crc32c_extend(bytewise, data.data() + i, 1);
    EXPECT_EQ(crc32c(data.data(), size), bytewise) << size;
  }
}

TEST(Crc32c, MaskRoundTripsAndChangesTheValue) {
  for (uint32_t crc : {0u, 1u, 0xE3069283u, 0xffffffffu}) {
    EXPECT_EQ(unmask_crc(mask_crc(crc)), crc);
    EXPECT_NE(mask_crc(crc), crc);
  }
}

}  // namespace
}  // namespace poce

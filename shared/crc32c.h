#pragma once
// CRC32C (Castagnoli), with the masking TFRecord applies to stored checksums.
#include <cstddef>
#include <cstdint>

namespace poce {

uint32_t crc32c_extend(uint32_t crc, const void* data, size_t size);
inline uint32_t crc32c(const void* data, size_t size) { return crc32c_extend(0, data, size); }
// The CRC of A followed by B from the CRCs of each and B's length (no pass over the bytes).
uint32_t crc32c_combine(uint32_t crc_a, uint32_t crc_b, size_t size_b);

// Masked so that a CRC over data that contains CRCs stays well distributed.
inline uint32_t mask_crc(uint32_t crc) { return ((crc >> 15) | (crc << 17)) + 0xa282ead8u; }
inline uint32_t unmask_crc(uint32_t masked) {
  uint32_t rot = masked - 0xa282ead8u;
  return (rot >> 17) | (rot << 15);
}

}  // namespace poce

#include "shared/crc32c.h"

#include <array>
#include <cstring>
#include <nmmintrin.h>

namespace poce {
namespace {

constexpr uint32_t kPolynomial = 0x82f63b78u;  // reflected Castagnoli

constexpr std::array<uint32_t, 256> make_table() {
  std::array<uint32_t, 256> table{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ kPolynomial : c >> 1;
    table[i] = c;
  }
  return table;
}
constexpr auto kTable = make_table();

uint32_t extend_portable(uint32_t crc, const uint8_t* p, size_t n) {
  for (size_t i = 0; i < n; ++i) crc = kTable[(crc ^ p[i]) & 0xff] ^ (crc >> 8);
  return crc;
}

// Multiplies a and b modulo the CRC polynomial (bit-reflected), as zlib's crc32_combine does.
uint32_t multiply_mod_p(uint32_t a, uint32_t b) {
  uint32_t m = 1u << 31, product = 0;
  for (;;) {
    if (a & m) {
      product ^= b;
      if ((a & (m - 1)) == 0) break;
    }
    m >>= 1;
    b = (b & 1) ? (b >> 1) ^ kPolynomial : b >> 1;
  }
  return product;
}

// x^(8 n) modulo the polynomial: the operator that appends n zero bytes to a CRC.
uint32_t zero_bytes_operator(size_t n) {
  uint32_t result = 1u << 31;  // x^0
  uint32_t power = 1u << 30;   // x^1
  for (size_t bits = 8 * n; bits; bits >>= 1) {
    if (bits & 1) result = multiply_mod_p(power, result);
    power = multiply_mod_p(power, power);
  }
  return result;
}

// The crc32 instruction has a latency of 3 cycles and a throughput of 1: three independent
// streams over thirds of a stripe keep it busy; their CRCs are then shifted and combined.
constexpr size_t kStripeLane = 8192;
const uint32_t kShiftOneLane = zero_bytes_operator(kStripeLane);

__attribute__((target("sse4.2"))) uint32_t extend_hardware(uint32_t crc, const uint8_t* p, size_t n) {
  for (; n >= 3 * kStripeLane; n -= 3 * kStripeLane, p += 3 * kStripeLane) {
    uint64_t c0 = crc, c1 = 0, c2 = 0;
    for (size_t i = 0; i < kStripeLane; i += 8) {
      uint64_t w0, w1, w2;
      std::memcpy(&w0, p + i, 8);
      std::memcpy(&w1, p + kStripeLane + i, 8);
      std::memcpy(&w2, p + 2 * kStripeLane + i, 8);
      c0 = _mm_crc32_u64(c0, w0);
      c1 = _mm_crc32_u64(c1, w1);
      c2 = _mm_crc32_u64(c2, w2);
    }
    // Lanes 1 and 2 ran from a zero register, which is the raw (uninverted) CRC: XOR-linear.
    crc = multiply_mod_p(kShiftOneLane, static_cast<uint32_t>(c0)) ^ static_cast<uint32_t>(c1);
    crc = multiply_mod_p(kShiftOneLane, crc) ^ static_cast<uint32_t>(c2);
  }
  uint64_t c = crc;
  for (; n >= 8; n -= 8, p += 8) {
    uint64_t word;
    std::memcpy(&word, p, 8);
    c = _mm_crc32_u64(c, word);
  }
  uint32_t c32 = static_cast<uint32_t>(c);
  for (; n > 0; --n, ++p) c32 = _mm_crc32_u8(c32, *p);
  return c32;
}

const bool kHasHardwareCrc = __builtin_cpu_supports("sse4.2");

}  // namespace

uint32_t crc32c_extend(uint32_t crc, const void* data, size_t size) {
  const auto* p = static_cast<const uint8_t*>(data);
  crc = ~crc;
  crc = kHasHardwareCrc ? extend_hardware(crc, p, size) : extend_portable(crc, p, size);
  return ~crc;
}

uint32_t crc32c_combine(uint32_t crc_a, uint32_t crc_b, size_t size_b) {
  return multiply_mod_p(zero_bytes_operator(size_b), crc_a) ^ crc_b;
}

}  // namespace poce

// Compiled with AVX-512 BF16 enabled (nn/CMakeLists.txt) and called only where
// kernels::available(): so this file includes no header with inline functions that another
// file could share (the linker might keep this file's AVX-512 copy for all of them).
#include "nn/bf16_kernels.h"

#include <immintrin.h>

#include <cstring>

namespace poce::nn::kernels {
namespace {

// oneDNN's chunks of a reduction, in pairs: 512 long (1024 in products whose k is over 1024)
constexpr int kChunkPairs = 256;
inline int chunk_pairs(int k) { return k > 1024 ? 2 * kChunkPairs : kChunkPairs; }
constexpr int kRowBlocks = 4;     // a tile is up to 4 x 16 rows ...
constexpr int kCols = 6;          // ... by up to 6 columns: 24 accumulators of the 32 registers

inline int min(int a, int b) { return a < b ? a : b; }
inline __mmask16 row_mask(int rows_left) { return rows_left >= 16 ? __mmask16(0xffff) : static_cast<__mmask16>((1u << rows_left) - 1); }

// x rounded to bf16 as to_bf16 (nn/matmul.h) does: ties to even, NaN quietened, no flushing.
inline __m256i round_bf16(__m512 x) {
  const __m512i bits = _mm512_castps_si512(x);
  const __m512i lsb = _mm512_and_si512(_mm512_srli_epi32(bits, 16), _mm512_set1_epi32(1));
  __m512i rounded = _mm512_srli_epi32(_mm512_add_epi32(bits, _mm512_add_epi32(lsb, _mm512_set1_epi32(0x7fff))), 16);
  const __mmask16 nan = _mm512_cmpgt_epu32_mask(_mm512_and_si512(bits, _mm512_set1_epi32(0x7fffffff)), _mm512_set1_epi32(0x7f800000));
  rounded = _mm512_mask_or_epi32(rounded, nan, _mm512_srli_epi32(bits, 16), _mm512_set1_epi32(0x40));
  return _mm512_cvtepi32_epi16(rounded);
}
// As oneDNN rounds a bf16 destination (VCVTNEPS2BF16).
inline __m256i convert_bf16(__m512 x) { return (__m256i)_mm512_cvtneps_pbh(x); }
inline __m512 widen_bf16(__m256i x) { return _mm512_castsi512_ps(_mm512_slli_epi32(_mm512_cvtepu16_epi32(x), 16)); }

// acc[i][c] = the sum over pairs p in [p0, p1), in order, of A's pair p of rows 16 i.. 16 i + 15
// (a[p * a_step + 32 i]) times B's pair (p, c) (b[p * b_step + c * b_col]).
template <int MB, int NB>
inline void dot_tile(const uint16_t* a, size_t a_step, const uint16_t* b, size_t b_step, size_t b_col, int p0, int p1, __m512 (&acc)[MB][NB]) {
#pragma GCC unroll 4
  for (int i = 0; i < MB; ++i)
#pragma GCC unroll 6
    for (int c = 0; c < NB; ++c) acc[i][c] = _mm512_setzero_ps();
  for (int p = p0; p < p1; ++p) {
    __m512bh a_pair[MB];
#pragma GCC unroll 4
    for (int i = 0; i < MB; ++i) a_pair[i] = (__m512bh)_mm512_loadu_si512(a + p * a_step + 32 * i);
#pragma GCC unroll 6
    for (int c = 0; c < NB; ++c) {
      int32_t pair;
      std::memcpy(&pair, b + p * b_step + c * b_col, sizeof pair);
      const __m512bh b_pair = (__m512bh)_mm512_set1_epi32(pair);
#pragma GCC unroll 4
      for (int i = 0; i < MB; ++i) acc[i][c] = _mm512_dpbf16_ps(acc[i][c], a_pair[i], b_pair);
    }
  }
}

// A tile's sums over all kpairs pairs as oneDNN forms them: each chunk from zero, the chunks
// added in order; then store(i, c, sum) for each.
template <int MB, int NB, class Store>
inline void chunked_tile(const uint16_t* a, size_t a_step, const uint16_t* b, size_t b_step, size_t b_col, int kpairs, int chunk, Store&& store) {
  __m512 acc[MB][NB];
  if (kpairs <= chunk) {
    dot_tile<MB, NB>(a, a_step, b, b_step, b_col, 0, kpairs, acc);
  } else {
    alignas(64) float total[MB][NB][16];
    for (int p0 = 0; p0 < kpairs; p0 += chunk) {
      const int p1 = min(p0 + chunk, kpairs);
      dot_tile<MB, NB>(a, a_step, b, b_step, b_col, p0, p1, acc);
      for (int i = 0; i < MB; ++i)
        for (int c = 0; c < NB; ++c) {
          if (p0 == 0) _mm512_store_ps(total[i][c], acc[i][c]);
          else if (p1 < kpairs) _mm512_store_ps(total[i][c], _mm512_add_ps(_mm512_load_ps(total[i][c]), acc[i][c]));
          else acc[i][c] = _mm512_add_ps(_mm512_load_ps(total[i][c]), acc[i][c]);
        }
    }
  }
#pragma GCC unroll 6
  for (int c = 0; c < NB; ++c)
#pragma GCC unroll 4
    for (int i = 0; i < MB; ++i) store(i, c, acc[i][c]);
}

// body.template operator()<MB, NB>() for 1 <= mb <= kRowBlocks, 1 <= nb <= kCols.
template <class Body>
inline void dispatch(int mb, int nb, Body&& body) {
#define POCE_TILE(M, N) \
  case (M) * 8 + (N): body.template operator()<M, N>(); break;
#define POCE_TILES(M) POCE_TILE(M, 1) POCE_TILE(M, 2) POCE_TILE(M, 3) POCE_TILE(M, 4) POCE_TILE(M, 5) POCE_TILE(M, 6)
  switch (mb * 8 + nb) { POCE_TILES(1) POCE_TILES(2) POCE_TILES(3) POCE_TILES(4) }
#undef POCE_TILES
#undef POCE_TILE
}

// Rows [r0, r1) of columns [j0, j0 + nb) (j0 even) of a column-major bf16 matrix, into pairs.
void interleave(const uint16_t* columns, int ld, int rows, int r0, int r1, int j0, int nb, uint16_t* pairs) {
  alignas(64) static constexpr uint16_t kOrder[32] = {0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23,
                                                      8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31};
  const __m512i order = _mm512_load_si512(kOrder);
  const size_t row_pad = static_cast<size_t>(pad16(rows));
  for (int c = 0; c < nb; c += 2) {
    const uint16_t* left = columns + static_cast<size_t>(j0 + c) * ld;
    const uint16_t* right = c + 1 < nb ? left + ld : nullptr;
    uint16_t* out = pairs + (static_cast<size_t>(j0 + c) / 2 * row_pad) * 2;
    for (int r = r0; r < r1; r += 16) {
      const __mmask16 mask = row_mask(rows - r);
      const __m256i lo = _mm256_maskz_loadu_epi16(mask, left + r);
      const __m256i hi = right ? _mm256_maskz_loadu_epi16(mask, right + r) : _mm256_setzero_si256();
      _mm512_storeu_si512(out + 2 * r, _mm512_permutexvar_epi16(order, _mm512_inserti64x4(_mm512_castsi256_si512(lo), hi, 1)));
    }
  }
}

// C = A B over column tiles of B, A packed (m x k), B's columns at b (leading dimension ldb):
// store(j, r, sum) for the 16 rows from r of column j; done(j0, nb, r0, r1) after each tile.
template <class Store, class Done>
void product(const uint16_t* a, int m, int k, const uint16_t* b, int ldb, int n, Store&& store, Done&& done) {
  const int kpairs = (k + 1) / 2, blocks = pad16(m) / 16;
  const size_t a_step = 2 * static_cast<size_t>(pad16(m));
  auto tile = [&](int blk, int j0) {
    const int mb = min(kRowBlocks, blocks - blk), nb = min(kCols, n - j0);
    dispatch(mb, nb, [&]<int MB, int NB>() {
      chunked_tile<MB, NB>(a + 32 * blk, a_step, b + static_cast<size_t>(j0) * ldb, 2, ldb, kpairs, chunk_pairs(k),
                           [&](int i, int c, __m512 sum) { store(j0 + c, 16 * (blk + i), sum); });
    });
    done(j0, nb, 16 * blk, min(16 * (blk + mb), m));
  };
  // A in L2: every row tile per column tile (B's columns read once); else a row tile at a time.
  if (packed_size(m, k) * 2 <= (512u << 10)) {
    for (int j0 = 0; j0 < n; j0 += kCols)
      for (int blk = 0; blk < blocks; blk += kRowBlocks) tile(blk, j0);
  } else {
    for (int blk = 0; blk < blocks; blk += kRowBlocks)
      for (int j0 = 0; j0 < n; j0 += kCols) tile(blk, j0);
  }
}

void no_pairs(int, int, int, int) {}

}  // namespace

void pack(const uint16_t* w, int rows, int cols, bool transpose, uint16_t* packed) {
  const int m = transpose ? cols : rows, k = transpose ? rows : cols;
  std::memset(packed, 0, packed_size(m, k) * sizeof(uint16_t));
  const size_t row_pad = static_cast<size_t>(pad16(m));
  for (int kk = 0; kk < k; ++kk)
    for (int i = 0; i < m; ++i) {
      const size_t from = transpose ? static_cast<size_t>(i) * rows + kk : static_cast<size_t>(kk) * rows + i;
      packed[(kk / 2 * row_pad + i) * 2 + (kk & 1)] = w[from];
    }
}

void round_input(const float* x, int rows, int ldx, int n, uint16_t* columns, int ld, uint16_t* pairs) {
  for (int j = 0; j < n; ++j)
    for (int r = 0; r < rows; r += 16) {
      const __mmask16 mask = row_mask(rows - r);
      _mm256_mask_storeu_epi16(columns + static_cast<size_t>(j) * ld + r, mask,
                               round_bf16(_mm512_maskz_loadu_ps(mask, x + static_cast<size_t>(j) * ldx + r)));
    }
  for (int j0 = 0; j0 < n; j0 += 2) interleave(columns, ld, rows, 0, rows, j0, min(2, n - j0), pairs);
}

void forward_relu(const uint16_t* w, int m, int k, const uint16_t* x, int ldx, int n, const float* bias, uint16_t* y, int ldy, uint16_t* y_pairs) {
  product(
      w, m, k, x, ldx, n,
      [&](int j, int r, __m512 sum) {
        const __mmask16 mask = row_mask(m - r);
        const __m512 out = _mm512_max_ps(_mm512_add_ps(sum, _mm512_maskz_loadu_ps(mask, bias + r)), _mm512_setzero_ps());
        _mm256_mask_storeu_epi16(y + static_cast<size_t>(j) * ldy + r, mask, convert_bf16(out));
      },
      [&](int j0, int nb, int r0, int r1) { interleave(y, ldy, m, r0, r1, j0, nb, y_pairs); });
}

void forward_bias(const uint16_t* w, int m, int k, const uint16_t* x, int ldx, int n, const float* bias, float* y) {
  product(
      w, m, k, x, ldx, n,
      [&](int j, int r, __m512 sum) {
        const __mmask16 mask = row_mask(m - r);
        _mm512_mask_storeu_ps(y + static_cast<size_t>(j) * m + r, mask, _mm512_add_ps(sum, _mm512_maskz_loadu_ps(mask, bias + r)));
      },
      no_pairs);
}

void input_grad_masked(const uint16_t* w_t, int m, int k, const uint16_t* delta, int ld_delta, int n, const uint16_t* y, int ldy,
                       uint16_t* d, int ldd, uint16_t* d_pairs, float* bias_grad) {
  product(
      w_t, m, k, delta, ld_delta, n,
      [&](int j, int r, __m512 sum) {
        const __mmask16 mask = row_mask(m - r);
        const __m256i y_bits = _mm256_maskz_loadu_epi16(mask, y + static_cast<size_t>(j) * ldy + r);
        const __m512 masked = _mm512_maskz_mov_ps(_mm256_mask_cmpgt_epi16_mask(mask, y_bits, _mm256_setzero_si256()), sum);
        _mm256_mask_storeu_epi16(d + static_cast<size_t>(j) * ldd + r, mask, round_bf16(masked));
        _mm512_mask_storeu_ps(bias_grad + r, mask, _mm512_add_ps(_mm512_maskz_loadu_ps(mask, bias_grad + r), masked));
      },
      [&](int j0, int nb, int r0, int r1) { interleave(d, ldd, m, r0, r1, j0, nb, d_pairs); });
}

void input_grad(const uint16_t* w_t, int m, int k, const uint16_t* delta, int ld_delta, int n, float* dx) {
  product(
      w_t, m, k, delta, ld_delta, n,
      [&](int j, int r, __m512 sum) { _mm512_mask_storeu_ps(dx + static_cast<size_t>(j) * m + r, row_mask(m - r), sum); }, no_pairs);
}

void weight_grad(const uint16_t* a, int m, const uint16_t* b, size_t b_step, int cols, int n, float* c, int ldc, float* scratch) {
  const int kpairs = (n + 1) / 2, blocks = pad16(m) / 16, row_pad = pad16(m);
  const size_t a_step = 2 * static_cast<size_t>(row_pad);
  // Chunk by chunk (both operands' chunk stays in L2), each tile's chunk sum kept in scratch.
  for (int p0 = 0; p0 < kpairs; p0 += kChunkPairs) {
    const int p1 = min(p0 + kChunkPairs, kpairs);
    const bool first = p0 == 0, last = p1 == kpairs;
    for (int blk = 0; blk < blocks; blk += kRowBlocks)
      for (int c0 = 0; c0 < cols; c0 += kCols) {
        dispatch(min(kRowBlocks, blocks - blk), min(kCols, cols - c0), [&]<int MB, int NB>() {
          __m512 acc[MB][NB];
          dot_tile<MB, NB>(a + 32 * blk, a_step, b + 2 * static_cast<size_t>(c0), b_step, 2, p0, p1, acc);
          for (int t = 0; t < NB; ++t)
            for (int i = 0; i < MB; ++i) {
              const int r = 16 * (blk + i), col = c0 + t;
              float* kept = scratch + static_cast<size_t>(col) * row_pad + r;
              __m512 sum = acc[i][t];
              if (!last) {
                _mm512_storeu_ps(kept, first ? sum : _mm512_add_ps(_mm512_loadu_ps(kept), sum));
                continue;
              }
              if (!first) sum = _mm512_add_ps(_mm512_loadu_ps(kept), sum);
              const __mmask16 mask = row_mask(m - r);
              float* out = c + static_cast<size_t>(col) * ldc + r;
              _mm512_mask_storeu_ps(out, mask, _mm512_add_ps(_mm512_maskz_loadu_ps(mask, out), sum));
            }
        });
      }
  }
}

void outer_masked(const uint16_t* w_top, int rows, const uint16_t* d_top, int n, const uint16_t* y, int ldy, uint16_t* d, int ldd,
                  uint16_t* d_pairs, float* bias_grad) {
  for (int r = 0; r < rows; r += 16) {
    const __mmask16 mask = row_mask(rows - r);
    const __m512 w = widen_bf16(_mm256_maskz_loadu_epi16(mask, w_top + r));
    __m512 sum = _mm512_maskz_loadu_ps(mask, bias_grad + r);
    for (int j = 0; j < n; ++j) {
      const __m256i y_bits = _mm256_maskz_loadu_epi16(mask, y + static_cast<size_t>(j) * ldy + r);
      const __mmask16 positive = _mm256_mask_cmpgt_epi16_mask(mask, y_bits, _mm256_setzero_si256());
      const uint32_t top_bits = static_cast<uint32_t>(d_top[j]) << 16;
      float top;
      std::memcpy(&top, &top_bits, sizeof top);
      const __m512 product = _mm512_maskz_mul_ps(positive, w, _mm512_set1_ps(top));
      _mm256_mask_storeu_epi16(d + static_cast<size_t>(j) * ldd + r, mask, round_bf16(product));
      sum = _mm512_add_ps(sum, product);
    }
    _mm512_mask_storeu_ps(bias_grad + r, mask, sum);
  }
  for (int j0 = 0; j0 < n; j0 += 2) interleave(d, ldd, rows, 0, rows, j0, min(2, n - j0), d_pairs);
}

}  // namespace poce::nn::kernels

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
// An input gradient's tile: up to 4 x 16 rows by 6 columns, 24 accumulators of the 32
// registers; a weight gradient's, whose A streams from L2, 2 x 16 rows by 12 (half the A loads).
constexpr int kRowBlocks = 4, kCols = 6, kGradRowBlocks = 2, kGradCols = 12;

// The tile's accumulators stay in registers only if its epilogue is inlined into it.
#define POCE_INLINE __attribute__((always_inline))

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
inline __m512 widen_bf16(__m256i x) { return _mm512_castsi512_ps(_mm512_slli_epi32(_mm512_cvtepu16_epi32(x), 16)); }

// acc[i][c] = the sum over pairs p in [p0, p1), in order, of A's pair p of rows 16 i.. 16 i + 15
// (a[p * a_step + 32 i]) times B's pair (p, c) (b[p * b_step + c * b_col]).
template <int MB, int NB, int KP = 0>
[[gnu::always_inline]] inline void dot_tile(const uint16_t* a, size_t a_step, const uint16_t* b, size_t b_step, size_t b_col, int p0, int p1, __m512 (&acc)[MB][NB]) {
  if constexpr (KP > 0) p1 = p0 + KP;
#pragma GCC unroll 4
  for (int i = 0; i < MB; ++i)
#pragma GCC unroll 12
    for (int c = 0; c < NB; ++c) acc[i][c] = _mm512_setzero_ps();
  for (int p = p0; p < p1; ++p) {
    __m512bh a_pair[MB];
#pragma GCC unroll 4
    for (int i = 0; i < MB; ++i) a_pair[i] = (__m512bh)_mm512_loadu_si512(a + p * a_step + 32 * i);
#pragma GCC unroll 12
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
// added in order; then finish(acc) with them.
template <int MB, int NB, class Finish>
[[gnu::always_inline]] inline void chunked_tile(const uint16_t* a, size_t a_step, const uint16_t* b, size_t b_step, size_t b_col, int kpairs, int chunk,
                                                Finish&& finish) {
  __m512 acc[MB][NB];
  if (kpairs == 64) {  // the commonest reduction (128 wide), its trip count known to the compiler
    dot_tile<MB, NB, 64>(a, a_step, b, b_step, b_col, 0, kpairs, acc);
    finish(acc);
    return;
  }
  if (kpairs <= chunk) {  // its own finish: joined with the path below, the sums would go through memory
    dot_tile<MB, NB>(a, a_step, b, b_step, b_col, 0, kpairs, acc);
    finish(acc);
    return;
  }
  {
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
  finish(acc);
}

// body.template operator()<MB, NB>() for the given 1 <= mb <= MaxMB, 1 <= nb <= MaxNB.
template <int MB, int NB, int MaxNB, class Body>
inline void dispatch_cols(int nb, Body& body) {
  if constexpr (NB <= MaxNB) {
    if (nb == NB) body.template operator()<MB, NB>();
    else dispatch_cols<MB, NB + 1, MaxNB>(nb, body);
  }
}
template <int MB, int MaxMB, int MaxNB, class Body>
inline void dispatch_rows(int mb, int nb, Body& body) {
  if constexpr (MB <= MaxMB) {
    if (mb == MB) dispatch_cols<MB, 1, MaxNB>(nb, body);
    else dispatch_rows<MB + 1, MaxMB, MaxNB>(mb, nb, body);
  }
}
template <int MaxMB, int MaxNB, class Body>
inline void dispatch(int mb, int nb, Body&& body) {
  dispatch_rows<1, MaxMB, MaxNB>(mb, nb, body);
}

// Rows r .. r + 15 of a column-major matrix: whole vectors where all 16 exist, masked at its end.
struct Rows {
  int r;
  bool whole;
  __mmask16 mask;
  Rows(int r, int rows) : r(r), whole(r + 16 <= rows), mask(row_mask(rows - r)) {}
  __m512 load(const float* column) const { return whole ? _mm512_loadu_ps(column + r) : _mm512_maskz_loadu_ps(mask, column + r); }
  __m256i load(const uint16_t* column) const {
    return whole ? _mm256_loadu_si256(reinterpret_cast<const __m256i*>(column + r)) : _mm256_maskz_loadu_epi16(mask, column + r);
  }
  void store(float* column, __m512 v) const {
    if (whole) _mm512_storeu_ps(column + r, v);
    else _mm512_mask_storeu_ps(column + r, mask, v);
  }
  void store(uint16_t* column, __m256i v) const {
    if (whole) _mm256_storeu_si256(reinterpret_cast<__m256i*>(column + r), v);
    else _mm256_mask_storeu_epi16(column + r, mask, v);
  }
};

// Two columns' 16 bf16 rows, interleaved as the pairs layout holds them.
inline __m512i interleaved(__m256i left, __m256i right) {
  alignas(64) static constexpr uint16_t kOrder[32] = {0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23,
                                                      8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31};
  return _mm512_permutexvar_epi16(_mm512_load_si512(kOrder), _mm512_inserti64x4(_mm512_castsi256_si512(left), right, 1));
}
// Where rows r.. of columns j and j + 1 (j even) go in the pairs layout (rows padded to row_pad).
inline uint16_t* pairs_at(uint16_t* pairs, size_t row_pad, int j, int r) { return pairs + (static_cast<size_t>(j / 2) * row_pad + r) * 2; }
// Rows `at` of bf16 columns j and j + 1 (j even; none right of the last) into columns (leading
// dimension ld) and pairs.
inline void store_pair(const Rows& at, uint16_t* columns, int ld, uint16_t* pairs, size_t row_pad, int j, __m256i left, __m256i right, bool has_right) {
  uint16_t* column = columns + static_cast<size_t>(j) * ld;
  at.store(column, left);
  if (has_right) at.store(column + ld, right);
  _mm512_storeu_si512(pairs_at(pairs, row_pad, j, at.r), interleaved(left, right));
}

// C = A B over tiles of B's columns, A packed (m x k), B's columns at b (leading dimension
// ldb): finish.template operator()<MB, NB>(j0, r0, acc) with the sums of rows r0.. of columns j0...
template <class Finish>
void product(const uint16_t* a, int m, int k, const uint16_t* b, int ldb, int n, const Finish finish) {
  const int kpairs = (k + 1) / 2, blocks = pad16(m) / 16;
  const size_t a_step = 2 * static_cast<size_t>(pad16(m));
  auto tile = [&](int blk, int j0) {
    dispatch<kRowBlocks, kCols>(min(kRowBlocks, blocks - blk), min(kCols, n - j0), [&]<int MB, int NB>() POCE_INLINE {
      chunked_tile<MB, NB>(a + 32 * blk, a_step, b + static_cast<size_t>(j0) * ldb, 2, ldb, kpairs, chunk_pairs(k),
                           [&](__m512 (&acc)[MB][NB]) POCE_INLINE { finish.template operator()<MB, NB>(j0, 16 * blk, acc); });
    });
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

// Columns [j0, j0 + count) of a column-major bf16 matrix (j0 even), as a pairs-layout matrix of
// its own: a weight gradient's chunk of the batch, in L2 while its tiles read it.
void interleave_chunk(const uint16_t* columns, int rows, int ld, int j0, int count, uint16_t* pairs) {
  const size_t row_pad = pad16(rows);
  for (int j = 0; j < count; j += 2) {
    const uint16_t* left = columns + static_cast<size_t>(j0 + j) * ld;
    for (int r = 0; r < rows; r += 16) {
      const Rows at(r, rows);
      _mm512_storeu_si512(pairs_at(pairs, row_pad, j, r), interleaved(at.load(left), j + 1 < count ? at.load(left + ld) : _mm256_setzero_si256()));
    }
  }
}

// C (m x cols, leading dimension ldc) += one chunk (`pairs` pairs) of A B^T: A in pairs (a_step
// per pair), B's pair (q, c) at b[q * b_step + 2 c]; sums (pad16(m) x cols) holds the chunks'
// sum until the last, which adds it to C as oneDNN does.
void accumulate_chunk(const uint16_t* a, int m, size_t a_step, const uint16_t* b, size_t b_step, int cols, int pairs, bool first, bool last, float* c,
                      int ldc, float* sums) {
  const int blocks = pad16(m) / 16, row_pad = pad16(m);
  for (int blk = 0; blk < blocks; blk += kGradRowBlocks)
    for (int c0 = 0; c0 < cols; c0 += kGradCols) {
      dispatch<kGradRowBlocks, kGradCols>(min(kGradRowBlocks, blocks - blk), min(kGradCols, cols - c0), [&]<int MB, int NB>() POCE_INLINE {
        __m512 acc[MB][NB];
        if (pairs == kChunkPairs) dot_tile<MB, NB, kChunkPairs>(a + 32 * blk, a_step, b + 2 * static_cast<size_t>(c0), b_step, 2, 0, pairs, acc);
        else dot_tile<MB, NB>(a + 32 * blk, a_step, b + 2 * static_cast<size_t>(c0), b_step, 2, 0, pairs, acc);
        for (int t = 0; t < NB; ++t)
          for (int i = 0; i < MB; ++i) {
            const int r = 16 * (blk + i), col = c0 + t;
            float* kept = sums + static_cast<size_t>(col) * row_pad + r;
            __m512 sum = acc[i][t];
            if (!last) {
              _mm512_storeu_ps(kept, first ? sum : _mm512_add_ps(_mm512_loadu_ps(kept), sum));
              continue;
            }
            if (!first) sum = _mm512_add_ps(_mm512_loadu_ps(kept), sum);
            const Rows at(r, m);
            float* out = c + static_cast<size_t>(col) * ldc;
            at.store(out, _mm512_add_ps(at.load(out), sum));
          }
      });
    }
}

// A weight gradient over n columns of x (rows = in, columns, leading dimension ldx) a chunk at a
// time: chunk(x's chunk in pairs, the chunk sums, its pairs [p0, p1), first, last), both in scratch.
template <class Chunk>
void over_chunks(const uint16_t* x, int ldx, int in, int n, float* scratch, Chunk&& chunk) {
  uint16_t* x_pairs = reinterpret_cast<uint16_t*>(scratch);
  float* sums = scratch + static_cast<size_t>(pad16(in)) * kChunkPairs;
  const int kpairs = (n + 1) / 2;
  for (int p0 = 0; p0 < kpairs; p0 += kChunkPairs) {
    const int p1 = min(p0 + kChunkPairs, kpairs);
    interleave_chunk(x, in, ldx, 2 * p0, min(2 * kChunkPairs, n - 2 * p0), x_pairs);
    chunk(x_pairs, sums, p0, p1, p0 == 0, p1 == kpairs);
  }
}

}  // namespace

void pack_transposed(const uint16_t* w, int rows, int cols, uint16_t* packed) {
  // W^T's pair (i, p) is W's column i's elements 2p and 2p + 1: one 32-bit word
  const size_t row_pad = static_cast<size_t>(pad16(cols));
  for (int i = 0; i < cols; ++i) {
    const uint16_t* column = w + static_cast<size_t>(i) * rows;
    for (int p = 0; p < rows / 2; ++p) std::memcpy(packed + (p * row_pad + i) * 2, column + 2 * p, 4);
    if (rows % 2 == 1) packed[(rows / 2 * row_pad + i) * 2] = column[rows - 1];
  }
}

void round_fp32(const float* x, int rows, int ldx, int n, uint16_t* columns, int ld, uint16_t* pairs) {
  for (int j = 0; j < n; j += 2) {
    const bool right = j + 1 < n;
    const float* from = x + static_cast<size_t>(j) * ldx;
    for (int r = 0; r < rows; r += 16) {
      const Rows at(r, rows);
      store_pair(at, columns, ld, pairs, pad16(rows), j, round_bf16(at.load(from)), right ? round_bf16(at.load(from + ldx)) : _mm256_setzero_si256(), right);
    }
  }
}

void input_grad_masked(const uint16_t* w_t, int m, int k, const uint16_t* delta, int ld_delta, int n, const uint16_t* y, int ldy,
                       uint16_t* d, int ldd, uint16_t* d_pairs, float* bias_grad) {
  const size_t pad = pad16(m);
  product(w_t, m, k, delta, ld_delta, n, [=]<int MB, int NB>(int j0, int r0, __m512 (&acc)[MB][NB]) POCE_INLINE {
    // Locals, not the closure's members: a vector store may alias anything, and the members would be reloaded after each.
    const int rows = m, ld_y = ldy, ld = ldd;
    const size_t row_pad = pad;
    const uint16_t* const relu_out = y;
    uint16_t *const out = d, *const out_pairs = d_pairs;
    float* const sums = bias_grad;
#pragma GCC unroll 4
    for (int i = 0; i < MB; ++i) {
      const Rows at(r0 + 16 * i, rows);
      __m512 sum = at.load(sums);
      // the ReLU's bf16 output, read as int16: > 0 where its sign bit and value are not 0
      auto masked = [&](int c) POCE_INLINE {
        return _mm512_maskz_mov_ps(_mm256_mask_cmpgt_epi16_mask(at.mask, at.load(relu_out + static_cast<size_t>(j0 + c) * ld_y), _mm256_setzero_si256()),
                                   acc[i][c]);
      };
#pragma GCC unroll 3
      for (int c = 0; c < NB; c += 2) {
        const bool has_right = c + 1 < NB;
        const __m512 left = masked(c), right = has_right ? masked(c + 1) : _mm512_setzero_ps();
        sum = _mm512_add_ps(sum, left);  // in column order
        if (has_right) sum = _mm512_add_ps(sum, right);
        store_pair(at, out, ld, out_pairs, row_pad, j0 + c, round_bf16(left), round_bf16(right), has_right);
      }
      at.store(sums, sum);
    }
  });
}

void input_grad(const uint16_t* w_t, int m, int k, const uint16_t* delta, int ld_delta, int n, float* dx) {
  product(w_t, m, k, delta, ld_delta, n, [=]<int MB, int NB>(int j0, int r0, __m512 (&acc)[MB][NB]) POCE_INLINE {
    const int rows = m;  // a local, as in input_grad_masked
    float* const out = dx;
    for (int i = 0; i < MB; ++i) {
      const Rows at(r0 + 16 * i, rows);
      for (int c = 0; c < NB; ++c) at.store(out + static_cast<size_t>(j0 + c) * rows, acc[i][c]);
    }
  });
}

size_t weight_grad_scratch(int out, int in) {
  const size_t sums = static_cast<size_t>(pad16(out)) * in;
  return static_cast<size_t>(pad16(in)) * kChunkPairs + (sums > static_cast<size_t>(pad16(in)) ? sums : pad16(in));
}

void weight_grad(const uint16_t* delta_pairs, int out, const uint16_t* x, int ldx, int in, int n, float* dw, float* scratch) {
  const size_t a_step = 2 * static_cast<size_t>(pad16(out)), b_step = 2 * static_cast<size_t>(pad16(in));
  over_chunks(x, ldx, in, n, scratch, [&](const uint16_t* x_pairs, float* sums, int p0, int p1, bool first, bool last) {
    accumulate_chunk(delta_pairs + p0 * a_step, out, a_step, x_pairs, b_step, in, p1 - p0, first, last, dw, out, sums);
  });
}

void weight_grad_one_output(const uint16_t* x, int ldx, int in, const uint16_t* d, int n, float* dw, float* scratch) {
  const size_t a_step = 2 * static_cast<size_t>(pad16(in));
  over_chunks(x, ldx, in, n, scratch, [&](const uint16_t* x_pairs, float* sums, int p0, int p1, bool first, bool last) {
    accumulate_chunk(x_pairs, in, a_step, d + 2 * static_cast<size_t>(p0), 2, 1, p1 - p0, first, last, dw, in, sums);
  });
}

void outer_masked(const uint16_t* w_top, int rows, const uint16_t* d_top, int n, const uint16_t* y, int ldy, uint16_t* d, int ldd,
                  uint16_t* d_pairs, float* bias_grad) {
  auto widen = [](uint16_t v) {
    const uint32_t bits = static_cast<uint32_t>(v) << 16;
    float f;
    std::memcpy(&f, &bits, sizeof f);
    return _mm512_set1_ps(f);
  };
  const size_t row_pad = pad16(rows);
  // Two columns at a time down all rows (the bias sums in memory, in column order), so that y
  // and the outputs stream once.
  for (int j = 0; j < n; j += 2) {
    const bool right = j + 1 < n;
    const __m512 top_left = widen(d_top[j]), top_right = right ? widen(d_top[j + 1]) : _mm512_setzero_ps();
    for (int r = 0; r < rows; r += 16) {
      const Rows at(r, rows);
      const __m512 w = widen_bf16(at.load(w_top));
      // the exact product w d_top where the ReLU's output is > 0
      auto product = [&](int column, __m512 top) {
        const __mmask16 positive = _mm256_mask_cmpgt_epi16_mask(at.mask, at.load(y + static_cast<size_t>(column) * ldy), _mm256_setzero_si256());
        return _mm512_maskz_mul_ps(positive, w, top);
      };
      const __m512 left = product(j, top_left), right_value = right ? product(j + 1, top_right) : _mm512_setzero_ps();
      __m512 sum = _mm512_add_ps(at.load(bias_grad), left);  // in column order
      if (right) sum = _mm512_add_ps(sum, right_value);
      at.store(bias_grad, sum);
      store_pair(at, d, ldd, d_pairs, row_pad, j, round_bf16(left), round_bf16(right_value), right);
    }
  }
}

}  // namespace poce::nn::kernels

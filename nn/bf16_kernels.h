#pragma once
// The bf16 networks' backward products in kernels of our own (AVX-512 BF16), with the passes
// around them done in their loads and stores: the ReLU mask, rounding and bias sum of each
// delta, and the interleaving that the weight gradient's reduction over the batch reads (where
// oneDNN copies both operands of that product first). On a CPU whose oneDNN ISA is
// avx512_core_bf16 they replace oneDNN's brgemm in the backward and give its bits: each output
// is the sum, in order, of from-zero dot products over 512-long chunks of the reduction
// (1024-long in an input gradient whose reduction is longer than 1024), two products at a time
// (VDPBF16PS), which is what oneDNN 2.6 computes there (tests/bf16_kernels_test.cc). The
// forward stays oneDNN's, as it is on every other CPU (AMX, or no native bf16: nn/matmul.h).
//
// Layouts (bf16, column-major):
//  - columns: a (rows x n) matrix; a delta's with an even leading dimension (a zero row pads an
//    odd one), so the pair (k, k+1) of a column is one 32-bit word;
//  - pairs: the same matrix as [ceil(n/2)][pad16(rows)][2], columns j and j + 1 interleaved
//    (rows padded to 16 with zeros, a zero column after an odd n): what reductions over the
//    batch read;
//  - packed: a GEMM's A (m x k) as [ceil(k/2)][pad16(m)][2].
// Buffers' padding must be zero (allocate them zeroed; the kernels never write it).
#include <cstddef>
#include <cstdint>

namespace poce::nn::kernels {

// Whether this CPU runs them (oneDNN's ISA is avx512_core_bf16); the default of enabled().
bool available();
// Whether bf16 networks built from now on use them (process-wide; tests and benches compare
// both paths). Setting true where !available() throws.
bool enabled();
void set_enabled(bool on);

inline int pad16(int rows) { return (rows + 15) / 16 * 16; }
inline int even(int n) { return (n + 1) / 2 * 2; }
// Elements of a (rows x n) matrix in the pairs layout, and of a packed m x k A.
inline size_t pairs_size(int rows, int n) { return static_cast<size_t>(even(n)) * pad16(rows); }
inline size_t packed_size(int m, int k) { return static_cast<size_t>(even(k)) * pad16(m); }

// W (rows x cols, plain column-major bf16) packed as the input gradient's A = W^T (cols x rows),
// into a buffer zeroed once (each pack rewrites everything but the padding).
void pack_transposed(const uint16_t* w, int rows, int cols, uint16_t* packed);
// An output layer's delta x (rows x n fp32, leading dimension ldx) rounded to bf16 as to_bf16
// does, into columns (leading dimension ld) and pairs.
void round_fp32(const float* x, int rows, int ldx, int n, uint16_t* columns, int ld, uint16_t* pairs);

// The delta below: D = (W^T delta) where y > 0, else 0, in bf16 (rounded as to_bf16) into
// columns (ldd) and pairs, bias_grad (m) += D's rows summed in column order. w_t: packed W^T
// (m x k: m = the layer's inputs); delta: columns (ld_delta); y: the ReLU's bf16 output (ldy).
void input_grad_masked(const uint16_t* w_t, int m, int k, const uint16_t* delta, int ld_delta, int n, const uint16_t* y, int ldy,
                       uint16_t* d, int ldd, uint16_t* d_pairs, float* bias_grad);
// dX = W^T delta in fp32 (leading dimension m).
void input_grad(const uint16_t* w_t, int m, int k, const uint16_t* delta, int ld_delta, int n, float* dx);
// dW (out x in, leading dimension out) += delta X^T over n columns: delta in pairs (out rows),
// x in columns (leading dimension ldx), interleaved a 512-column chunk at a time into scratch
// (weight_grad_scratch(out, in) floats).
void weight_grad(const uint16_t* delta_pairs, int out, const uint16_t* x, int ldx, int in, int n, float* dw, float* scratch);
// A one-output top's dw (1 x in) += d X^T, X's pairs the rows of the product: d holds n bf16,
// zero-padded to an even length; scratch: weight_grad_scratch(1, in) floats.
void weight_grad_one_output(const uint16_t* x, int ldx, int in, const uint16_t* d, int n, float* dw, float* scratch);
size_t weight_grad_scratch(int out, int in);
// The delta below a one-output top: D = w_top^T d_top where y > 0 (exact products rounded as
// to_bf16), into columns (ldd) and pairs; bias_grad (rows) += D's rows in column order.
void outer_masked(const uint16_t* w_top, int rows, const uint16_t* d_top, int n, const uint16_t* y, int ldy, uint16_t* d, int ldd,
                  uint16_t* d_pairs, float* bias_grad);

}  // namespace poce::nn::kernels

// Our bf16 kernels (nn/bf16_kernels.h) give oneDNN's bits: each against the oneDNN GEMM it
// replaces and the pass that followed it, at shapes with ragged row blocks and column tiles,
// odd reductions, and reductions longer than one 512-long chunk. Where the CPU does not run
// them (AMX, or no native bf16), oneDNN multiplies and there is nothing to compare.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <vector>

#include "nn/bf16_kernels.h"
#include "nn/matmul.h"
#include "shared/rng.h"

namespace poce::nn {
namespace {

#define POCE_SKIP_WITHOUT_KERNELS() \
  if (!kernels::available()) GTEST_SKIP() << "oneDNN's ISA here is " << matmul_isa() << ": our kernels do not run"

std::vector<uint16_t> random_bf16(Rng& rng, size_t count, double scale) {
  std::vector<uint16_t> v(count);
  for (auto& e : v) e = to_bf16(static_cast<float>(scale * rng.normal()));
  return v;
}
std::vector<float> random_floats(Rng& rng, size_t count, double scale) {
  std::vector<float> v(count);
  for (auto& e : v) e = static_cast<float>(scale * rng.normal());
  return v;
}
// A plain (rows x n, leading dimension rows) matrix in the columns layout (leading dimension ld).
std::vector<uint16_t> columns(const std::vector<uint16_t>& plain, int rows, int n, int ld) {
  std::vector<uint16_t> out(static_cast<size_t>(ld) * n, 0);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < rows; ++i) out[static_cast<size_t>(j) * ld + i] = plain[static_cast<size_t>(j) * rows + i];
  return out;
}
// A (rows x n) matrix with leading dimension ld in the pairs layout, element by element.
std::vector<uint16_t> pairs(const std::vector<uint16_t>& m, int rows, int n, int ld) {
  std::vector<uint16_t> out(kernels::pairs_size(rows, n), 0);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < rows; ++i) out[(static_cast<size_t>(j / 2) * kernels::pad16(rows) + i) * 2 + (j & 1)] = m[static_cast<size_t>(j) * ld + i];
  return out;
}
// W (rows x cols) packed as our kernels read W^T.
std::vector<uint16_t> packed_transposed(const std::vector<uint16_t>& w, int rows, int cols) {
  std::vector<uint16_t> out(kernels::packed_size(cols, rows));
  kernels::pack_transposed(w.data(), rows, cols, out.data());
  return out;
}
// The index of the first element where two buffers differ, or -1.
template <typename T>
long first_difference(const std::vector<T>& a, const std::vector<T>& b) {
  if (a.size() != b.size()) return 0;
  for (size_t i = 0; i < a.size(); ++i)
    if (std::memcmp(&a[i], &b[i], sizeof(T)) != 0) return static_cast<long>(i);
  return -1;
}

struct Shape {
  int m, n, k;
};
// Row blocks of 16 with a ragged last one (3, 47, 200), column tiles of 6 with a ragged last
// one (1, 7, 257), odd reductions (47) and ones past one chunk: 601 = 512 + 89, and past 1024,
// where oneDNN's chunks are 1024 long, 2100 = 1024 + 1024 + 52.
const Shape kShapes[] = {{3, 7, 47}, {47, 257, 128}, {128, 1, 47}, {200, 13, 2100}, {16, 12, 2}, {130, 64, 601}};

// dX = W^T delta, alone (fp32) and with the layer below's ReLU mask, rounding and bias sum,
// as oneDNN's product and then Mlp's pass over it formed them.
TEST(Bf16Kernels, InputGradientsAreOneDnnsProductsAndTheMaskPass) {
  POCE_SKIP_WITHOUT_KERNELS();
  Rng rng(4);
  for (const Shape& s : kShapes) {
    const int in = s.m, out = s.k, n = s.n;  // W is out x in
    const auto w = random_bf16(rng, static_cast<size_t>(out) * in, 0.2), delta = random_bf16(rng, static_cast<size_t>(out) * n, 1.0),
               y = random_bf16(rng, static_cast<size_t>(in) * n, 1.0);
    const auto w_t = packed_transposed(w, out, in);
    const int ld_delta = kernels::even(out), ld = kernels::even(in);
    const auto delta_columns = columns(delta, out, n, ld_delta), y_columns = columns(y, in, n, ld);
    std::vector<float> dx_onednn(static_cast<size_t>(in) * n), dx(dx_onednn.size());
    Bf16Gemm(in, n, out, true, false, GemmOutput::kStore).run(w.data(), delta.data(), dx_onednn.data());
    kernels::input_grad(w_t.data(), in, out, delta_columns.data(), ld_delta, n, dx.data());
    EXPECT_EQ(first_difference(dx, dx_onednn), -1) << in << "x" << n << "x" << out;

    std::vector<uint16_t> d_expected(static_cast<size_t>(ld) * n, 0);
    std::vector<float> bias_expected = random_floats(rng, in, 0.1), bias_grad = bias_expected;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < in; ++i) {
        const float d = static_cast<int16_t>(y[static_cast<size_t>(j) * in + i]) > 0 ? dx_onednn[static_cast<size_t>(j) * in + i] : 0.0f;
        d_expected[static_cast<size_t>(j) * ld + i] = to_bf16(d);
        bias_expected[i] += d;
      }
    std::vector<uint16_t> d(d_expected.size(), 0), d_pairs(kernels::pairs_size(in, n), 0);
    kernels::input_grad_masked(w_t.data(), in, out, delta_columns.data(), ld_delta, n, y_columns.data(), ld, d.data(), ld, d_pairs.data(), bias_grad.data());
    EXPECT_EQ(first_difference(d, d_expected), -1) << in << "x" << n << "x" << out;
    EXPECT_EQ(first_difference(d_pairs, pairs(d_expected, in, n, ld)), -1) << in << "x" << n << "x" << out;
    EXPECT_EQ(first_difference(bias_grad, bias_expected), -1) << in << "x" << n << "x" << out;
  }
}

// dW += delta X^T over a batch (X's columns interleaved a chunk at a time): one chunk, several,
// an odd batch, odd inputs; and a one-row delta (a one-output top) with X as the vector operand.
TEST(Bf16Kernels, WeightGradientsAreOneDnnsAccumulatingGemms) {
  POCE_SKIP_WITHOUT_KERNELS();
  Rng rng(5);
  for (const Shape& s : {Shape{128, 47, 256}, Shape{3, 130, 1100}, Shape{47, 7, 513}, Shape{200, 13, 2049}, Shape{1, 128, 1025}, Shape{1, 3, 5}}) {
    const int out = s.m, in = s.n, n = s.k;
    const auto delta = random_bf16(rng, static_cast<size_t>(out) * n, 1.0), x = random_bf16(rng, static_cast<size_t>(in) * n, 1.0);
    const auto dw_start = random_floats(rng, static_cast<size_t>(out) * in, 0.1);
    std::vector<float> dw_onednn = dw_start, dw = dw_start;
    Bf16Gemm(out, in, n, false, true, GemmOutput::kAccumulate).run(delta.data(), x.data(), dw_onednn.data());
    const int ldx = kernels::even(in);
    const auto x_columns = columns(x, in, n, ldx);
    std::vector<float> scratch(kernels::weight_grad_scratch(out, in));
    if (out == 1) {  // dw^T += X d^T: X's pairs the rows, d (an even-length row) broadcast
      std::vector<uint16_t> delta_even(kernels::even(n), 0);
      std::copy(delta.begin(), delta.end(), delta_even.begin());
      kernels::weight_grad_one_output(x_columns.data(), ldx, in, delta_even.data(), n, dw.data(), scratch.data());
    } else {
      kernels::weight_grad(pairs(delta, out, n, out).data(), out, x_columns.data(), ldx, in, n, dw.data(), scratch.data());
    }
    EXPECT_EQ(first_difference(dw, dw_onednn), -1) << out << "x" << in << "x" << n;
  }
}

// The small passes: an output's delta rounded as to_bf16, and a one-output top's delta below.
TEST(Bf16Kernels, RoundingAndTheOneOutputDeltaAreThePasses) {
  POCE_SKIP_WITHOUT_KERNELS();
  Rng rng(6);
  for (const Shape& s : kShapes) {
    const int rows = s.m, n = s.n, ld = kernels::even(rows), ldx = rows + 3;
    const auto x = random_floats(rng, static_cast<size_t>(ldx) * n, 2.0);
    std::vector<uint16_t> expected(static_cast<size_t>(ld) * n, 0), got(expected.size(), 0), got_pairs(kernels::pairs_size(rows, n), 0);
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < rows; ++i) expected[static_cast<size_t>(j) * ld + i] = to_bf16(x[static_cast<size_t>(j) * ldx + i]);
    kernels::round_fp32(x.data(), rows, ldx, n, got.data(), ld, got_pairs.data());
    EXPECT_EQ(first_difference(got, expected), -1) << rows << "x" << n;
    EXPECT_EQ(first_difference(got_pairs, pairs(expected, rows, n, ld)), -1) << rows << "x" << n;

    const auto w_top = random_bf16(rng, rows, 0.5), d_top = random_bf16(rng, n, 1.0), y = random_bf16(rng, static_cast<size_t>(ld) * n, 1.0);
    std::vector<float> bias_expected = random_floats(rng, rows, 0.1), bias_grad = bias_expected;
    std::fill(expected.begin(), expected.end(), 0);
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < rows; ++i) {
        const size_t at = static_cast<size_t>(j) * ld + i;
        const float d = static_cast<int16_t>(y[at]) > 0 ? from_bf16(w_top[i]) * from_bf16(d_top[j]) : 0.0f;
        expected[at] = to_bf16(d);
        bias_expected[i] += d;
      }
    std::fill(got.begin(), got.end(), 0);
    kernels::outer_masked(w_top.data(), rows, d_top.data(), n, y.data(), ld, got.data(), ld, got_pairs.data(), bias_grad.data());
    EXPECT_EQ(first_difference(got, expected), -1) << rows << "x" << n;
    EXPECT_EQ(first_difference(got_pairs, pairs(expected, rows, n, ld)), -1) << rows << "x" << n;
    EXPECT_EQ(first_difference(bias_grad, bias_expected), -1) << rows << "x" << n;
  }
}

TEST(Bf16Kernels, TurningThemOnWhereTheyCannotRunIsRefused) {
  if (kernels::available()) {
    kernels::set_enabled(false);
    EXPECT_FALSE(kernels::enabled());
    kernels::set_enabled(true);
    EXPECT_TRUE(kernels::enabled());
  } else {
    EXPECT_FALSE(kernels::enabled());
    EXPECT_ANY_THROW(kernels::set_enabled(true));
  }
}

}  // namespace
}  // namespace poce::nn

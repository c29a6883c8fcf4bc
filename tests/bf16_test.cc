// The bf16 matrix path: rounding, every GEMM form against a double reference, and every
// layer and loss of the network core against the fp32 path with the same parameters, within
// what bf16's 8-bit mantissa allows. (Gradient checks stay on the double path: nn_test.)
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

#include "shared/error.h"
#include "tests/test_util.h"
#include "shared/rng.h"
#include "nn/cvae.h"
#include "nn/losses.h"
#include "nn/bf16_kernels.h"
#include "nn/matmul.h"
#include "nn/policy.h"
#include "nn/twin_critic.h"

namespace poce::nn {
namespace {

constexpr double kUnit = 1.0 / 256;  // bf16 keeps 8 significant bits: rounding moves x by at most 2^-8 |x|

Matrix<float> random(Rng& rng, int rows, int cols) {
  Matrix<float> m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.normal());
  return m;
}

double relative_error(const Matrix<float>& a, const Matrix<float>& b) { return (a - b).norm() / b.norm(); }

// bf16 values as doubles (a column-major rows x cols matrix).
Matrix<double> doubles(const uint16_t* v, int rows, int cols) {
  Matrix<double> m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = from_bf16(v[i]);
  return m;
}
// Each value rounded to bf16 once, as the GEMMs read it.
Matrix<double> rounded(const Matrix<double>& m) {
  Matrix<double> r = m;
  for (Eigen::Index i = 0; i < r.size(); ++i) r.data()[i] = from_bf16(to_bf16(static_cast<float>(r.data()[i])));
  return r;
}
double close(const Matrix<double>& got, const Matrix<double>& expected) { return (got - expected).norm() / expected.norm(); }

// Networks built inside the scope multiply in bf16.
struct Bf16Scope {
  Bf16Scope() { set_default_precision(Precision::kBf16); }
  ~Bf16Scope() { set_default_precision(Precision::kFp32); }
};
// ... on oneDNN's GEMMs, or on our kernels (nn/bf16_kernels.h).
struct KernelsScope {
  explicit KernelsScope(bool ours) { kernels::set_enabled(ours); }
  ~KernelsScope() { kernels::set_enabled(kernels::available()); }
};
// The engines a bf16 network multiplies on here: oneDNN's, and ours where the CPU runs them.
std::vector<bool> engines() { return kernels::available() ? std::vector<bool>{false, true} : std::vector<bool>{false}; }

TEST(Bf16, RoundsToNearestEven) {
  EXPECT_EQ(to_bf16(1.0f), 0x3f80);
  EXPECT_EQ(from_bf16(to_bf16(-2.5f)), -2.5f);
  // 1 + 2^-8 lies halfway between 1 and 1 + 2^-7: ties go to the even mantissa (1).
  EXPECT_EQ(from_bf16(to_bf16(1.0f + 1.0f / 256)), 1.0f);
  EXPECT_EQ(from_bf16(to_bf16(1.0f + 3.0f / 256)), 1.0f + 4.0f / 256);
  EXPECT_TRUE(std::isnan(from_bf16(to_bf16(std::numeric_limits<float>::quiet_NaN()))));
  EXPECT_EQ(from_bf16(to_bf16(INFINITY)), INFINITY);
  Rng rng(1);
  for (int i = 0; i < 1000; ++i) {
    const float x = static_cast<float>(rng.normal() * 100);
    EXPECT_LE(std::fabs(from_bf16(to_bf16(x)) - x), std::fabs(x) * kUnit) << x;
  }
}

// bf16 where oneDNN has it; elsewhere --precision bf16 is refused naming the flag and the
// ISA, and auto picks fp32.
TEST(Bf16, ThePrecisionFlagSaysWhatThisCpuLacks) {
  EXPECT_EQ(parse_precision("auto"), native_bf16() ? Precision::kBf16 : Precision::kFp32);
  EXPECT_TRUE(!native_bf16() || bf16_available());
  if (bf16_available()) {
    EXPECT_EQ(parse_precision("bf16"), Precision::kBf16);
  } else {
    const std::string message = poce::testing::error_of([] { parse_precision("bf16"); });
    EXPECT_NE(message.find("--precision bf16"), std::string::npos) << message;
    EXPECT_NE(message.find(matmul_isa()), std::string::npos) << message;
  }
}

TEST(Bf16, EveryGemmFormMatchesADoubleProductOfTheRoundedInputs) {
  POCE_SKIP_WITHOUT_BF16();
  Rng rng(2);
  for (auto [m, n, k] : {std::array{37, 19, 53}, std::array{256, 96, 64}, std::array{1, 96, 64}, std::array{96, 1, 64}, std::array{64, 15, 96}})
    for (bool trans_a : {false, true})
      for (bool trans_b : {false, true})
        for (GemmOutput output : {GemmOutput::kStore, GemmOutput::kAccumulate, GemmOutput::kBias, GemmOutput::kBiasRelu}) {
          const Matrix<float> a = trans_a ? random(rng, k, m) : random(rng, m, k), b = trans_b ? random(rng, n, k) : random(rng, k, n);
          const Matrix<float> start = random(rng, m, n), bias = random(rng, m, 1);
          std::vector<uint16_t> a16(a.size()), b16(b.size());
          to_bf16(a.data(), a16.data(), a16.size());
          to_bf16(b.data(), b16.data(), b16.size());
          Matrix<double> ad(a.rows(), a.cols()), bd(b.rows(), b.cols());
          for (Eigen::Index i = 0; i < a.size(); ++i) ad.data()[i] = from_bf16(a16[i]);
          for (Eigen::Index i = 0; i < b.size(); ++i) bd.data()[i] = from_bf16(b16[i]);
          Matrix<double> expected = (trans_a ? Matrix<double>(ad.transpose()) : ad) * (trans_b ? Matrix<double>(bd.transpose()) : bd);
          if (output == GemmOutput::kAccumulate) expected += start.cast<double>();
          if (output == GemmOutput::kBias || output == GemmOutput::kBiasRelu) expected.colwise() += bias.col(0).cast<double>();
          if (output == GemmOutput::kBiasRelu) expected = expected.cwiseMax(0.0);
          Matrix<float> c = start, c_packed = start;
          Bf16Gemm gemm(m, n, k, trans_a, trans_b, output);
          // A packed once in oneDNN's layout gives the same bits as A read plain
          PackedOperand packed(m, k, trans_a);
          packed.pack(a16.data());
          Bf16Gemm packed_gemm(m, n, k, trans_a, trans_b, output, &packed);
          const uint16_t* a_packed = packed_gemm.reads_packed() ? packed.data() : a16.data();
          const std::string form = std::to_string(m) + "x" + std::to_string(n) + "x" + std::to_string(k) + (trans_a ? " A^T" : "") +
                                   (trans_b ? " B^T" : "") + " output " + std::to_string(static_cast<int>(output));
          if (output == GemmOutput::kBiasRelu) {  // bf16 out: each value the fp32 result rounded once
            std::vector<uint16_t> c16(static_cast<size_t>(m) * n), c16_packed(c16.size());
            gemm.run(a16.data(), b16.data(), c16.data(), bias.data());
            packed_gemm.run(a_packed, b16.data(), c16_packed.data(), bias.data());
            EXPECT_EQ(c16, c16_packed) << form;
            for (Eigen::Index i = 0; i < c.size(); ++i) c.data()[i] = from_bf16(c16[i]);
            EXPECT_EQ(c.minCoeff(), 0.0f) << form;
            for (Eigen::Index i = 0; i < c.size(); ++i)
              ASSERT_LE(std::abs(c.data()[i] - expected.data()[i]), std::ldexp(std::abs(expected.data()[i]), -8) + 1e-6) << form << " at " << i;
            EXPECT_THROW(gemm.run(a16.data(), b16.data(), c.data(), bias.data()), Error) << form;  // an fp32 destination
          } else {
            gemm.run(a16.data(), b16.data(), c.data(), bias.data());
            packed_gemm.run(a_packed, b16.data(), c_packed.data(), bias.data());
            EXPECT_EQ(c, c_packed) << form;
            // fp32 accumulation of exactly representable products: only summation rounding remains.
            EXPECT_LT((c.cast<double>() - expected).norm() / expected.norm(), 1e-6) << form;
          }
          if (native_bf16()) {
            EXPECT_EQ(gemm.implementation().find("ref"), std::string::npos) << form << ": " << gemm.implementation();
            EXPECT_TRUE(packed_gemm.reads_packed() || m == 1) << form;  // oneDNN keeps a one-column A plain
          }
        }
  Bf16Gemm biased(4, 4, 4, false, false, GemmOutput::kBias);
  std::vector<uint16_t> a(16, to_bf16(1.0f));
  std::vector<float> c(16);
  EXPECT_THROW(biased.run(a.data(), a.data(), c.data()), Error);
}

// A copy of a packed operand packs into a buffer of its own (a target network and its
// critic hold different weights).
TEST(Bf16, APackedOperandsCopyHasItsOwnValues) {
  POCE_SKIP_WITHOUT_BF16();
  std::vector<uint16_t> ones(64 * 32, to_bf16(1.0f)), twos(ones.size(), to_bf16(2.0f)), b(32 * 8, to_bf16(1.0f));
  PackedOperand original(64, 32, false);
  original.pack(ones.data());
  PackedOperand copy = original;
  copy.pack(twos.data());
  Bf16Gemm gemm(64, 8, 32, false, false, GemmOutput::kStore, &original);
  std::vector<float> c(64 * 8);
  gemm.run(gemm.reads_packed() ? original.data() : ones.data(), b.data(), c.data());
  EXPECT_EQ(c.front(), 32.0f);
  gemm.run(gemm.reads_packed() ? copy.data() : twos.data(), b.data(), c.data());
  EXPECT_EQ(c.back(), 64.0f);
  EXPECT_THROW(Bf16Gemm(32, 8, 64, false, false, GemmOutput::kStore, &original), Error);  // another shape
}

// The backward's input gradients run a block of columns at a time, each masked as it is
// written, with the weights packed: at a batch that leaves a ragged last block, every layer's
// gradients are still the products of their bf16 operands.
TEST(Bf16, BlockwiseInputGradientsAreTheWholeBatchsProducts) {
  POCE_SKIP_WITHOUT_BF16();
  for (bool ours : engines()) {
  KernelsScope engine(ours);
  Rng rng(6);
  Bf16Scope scope;
  const std::vector<int> sizes{10, 128, 96, 3};  // even widths: each layer's bf16 input has no padding row
  const int batch = 700;  // blocks of 512 columns under the 128-wide layer, 672 under the 96-wide one
  Mlp<float> net(sizes);
  net.init(rng);
  const Mlp<float>& weights = net;
  auto ws = net.workspace(batch);
  const Matrix<float> x = random(rng, 10, batch), dy = random(rng, 3, batch);
  net.forward(x, ws);
  net.zero_grad();
  net.backward(x, dy, ws, true);
  ASSERT_EQ(net.own_kernels(), ours);
  if (native_bf16() && !ours) {
    for (int l = 0; l < net.layers(); ++l) EXPECT_TRUE(ws.bf16->forward[l].reads_packed() && ws.bf16->input_grad[l].reads_packed()) << l;
  }
  Matrix<double> delta = dy.cast<double>();  // the top layer's: no output activation
  for (int l = net.layers() - 1; l >= 0; --l) {
    const Matrix<double> input = doubles(ws.bf16->input[l].data(), sizes[l], batch), w = rounded(weights.weight(l).cast<double>());
    EXPECT_LT(close(net.bias_grad(l).cast<double>(), delta.rowwise().sum()), 1e-5) << "layer " << l;
    EXPECT_LT(close(net.weight_grad(l).cast<double>(), rounded(delta) * input.transpose()), 1e-4) << "layer " << l;
    const Matrix<double> below = w.transpose() * rounded(delta);
    if (l == 0) {
      EXPECT_LT(close(ws.input_grad.cast<double>(), below), 1e-5);
    } else {
      delta = (input.array() > 0).select(below, 0.0);  // input: layer l - 1's ReLU output
    }
  }
  }
}

// A one-output network (every critic) multiplies its top layer transposed and forms the delta
// below it in its masking pass, not by a GEMM: each is still the product of the bf16 operands.
TEST(Bf16, OneOutputNetworksAreProductsOfTheirBf16Operands) {
  POCE_SKIP_WITHOUT_BF16();
  for (bool ours : engines()) {
  KernelsScope engine(ours);
  Rng rng(5);
  Bf16Scope scope;
  for (const std::vector<int>& sizes : {std::vector<int>{10, 32, 48, 1}, std::vector<int>{10, 48, 1}, std::vector<int>{10, 1}}) {
    Mlp<float> net(sizes);
    net.init(rng);
    const Mlp<float>& weights = net;  // the const view leaves the bf16 copy current
    const int batch = 300, top = net.layers() - 1;
    auto ws = net.workspace(batch);
    const Matrix<float> x = random(rng, 10, batch), dy = random(rng, 1, batch);
    const Matrix<double> y = net.forward(x, ws).cast<double>();
    net.zero_grad();
    net.backward(x, dy, ws, true);
    const std::string shape = std::to_string(sizes.size() - 1) + " layers";
    const Matrix<double> h = doubles(ws.bf16->input[top].data(), sizes[top], batch), d = rounded(dy.cast<double>());
    const Matrix<double> w = rounded(weights.weight(top).cast<double>());
    EXPECT_LT(close(y, (w * h).array() + weights.bias(top)[0]), 1e-6) << shape;
    EXPECT_LT(close(net.weight_grad(top).cast<double>(), d * h.transpose()), 1e-6) << shape;
    EXPECT_NEAR(net.bias_grad(top)[0], dy.cast<double>().sum(), 1e-5) << shape;
    if (top == 0) {
      EXPECT_LT(close(ws.input_grad.cast<double>(), w.transpose() * d), 1e-6) << shape;
      continue;
    }
    // The layer below: the ReLU mask of its output h times the exact products w^T d.
    const Matrix<double> below = (h.array() > 0).select(w.transpose() * d, 0.0);
    const Matrix<double> below_input = doubles(ws.bf16->input[top - 1].data(), sizes[top - 1], batch);
    EXPECT_LT(close(net.bias_grad(top - 1).cast<double>(), below.rowwise().sum()), 1e-6) << shape;
    EXPECT_LT(close(net.weight_grad(top - 1).cast<double>(), rounded(below) * below_input.transpose()), 1e-6) << shape;
    if (top == 1) {
      EXPECT_LT(close(ws.input_grad.cast<double>(), rounded(weights.weight(0).cast<double>()).transpose() * rounded(below)), 1e-6) << shape;
    }
  }
  }
}

// Our kernels give a network oneDNN's bits: the forward, every parameter gradient and the
// input gradient, for critics (one output, odd inputs), a multi-output net with a tanh top, a
// batch of one, at batches with ragged tiles and weight gradients over several 512-long chunks
// (networks wider than 128 keep oneDNN's backward, where it measured the faster).
TEST(Bf16, OurKernelsGiveOneDnnsBitsForWholeNetworks) {
  POCE_SKIP_WITHOUT_BF16();
  if (!kernels::available()) GTEST_SKIP() << "our kernels do not run on " << matmul_isa();
  Bf16Scope scope;
  {
    KernelsScope engine(true);
    EXPECT_FALSE(Mlp<float>({47, 256, 1}).own_kernels());  // wider than 128: oneDNN's backward
    EXPECT_FALSE(Mlp<float>({47, 1}).own_kernels());       // a one-output top with no layer below
  }
  struct Case {
    std::vector<int> sizes;
    Activation output;
    int batch;
  };
  for (const Case& c : {Case{{47, 128, 128, 1}, Activation::kNone, 1100}, Case{{10, 128, 96, 3}, Activation::kNone, 257},
                        Case{{33, 64, 64, 7}, Activation::kTanh, 600}, Case{{12, 128, 128, 5}, Activation::kNone, 37}, Case{{47, 128, 1}, Activation::kNone, 1}}) {
    Rng rng(11);
    std::optional<Mlp<float>> nets[2];
    for (int ours = 0; ours < 2; ++ours) {
      KernelsScope engine(ours == 1);
      nets[ours].emplace(c.sizes, c.output);
      ASSERT_EQ(nets[ours]->own_kernels(), ours == 1);
    }
    nets[0]->init(rng);
    nets[1]->params() = nets[0]->params();
    const Matrix<float> x = random(rng, c.sizes.front(), c.batch), dy = random(rng, c.sizes.back(), c.batch);
    Matrix<float> y[2], dx[2];
    Vector<float> grads[2];
    for (int ours = 0; ours < 2; ++ours) {
      auto ws = nets[ours]->workspace(c.batch);
      y[ours] = nets[ours]->forward(x, ws);
      nets[ours]->zero_grad();
      nets[ours]->backward(x, dy, ws, true);
      grads[ours] = nets[ours]->grads();
      dx[ours] = ws.input_grad;
    }
    const std::string shape = std::to_string(c.sizes.front()) + "-" + std::to_string(c.sizes[1]) + "-..-" + std::to_string(c.sizes.back()) + " at " + std::to_string(c.batch);
    auto same = [](const auto& a, const auto& b) { return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(float) * a.size()) == 0; };
    EXPECT_TRUE(same(y[0], y[1])) << shape;
    EXPECT_TRUE(same(grads[0], grads[1])) << shape;
    EXPECT_TRUE(same(dx[0], dx[1])) << shape;
  }
}

TEST(Bf16, LayersAndLossesStayWithinBf16OfFp32) {
  POCE_SKIP_WITHOUT_BF16();
  Rng rng(3);
  TanhGaussianPolicy<float> policy32(12, 3, {64, 64});
  TwinCritic<float> critic32(12, 3, {64, 64});
  policy32.net().init(rng);
  critic32.q1().init(rng);
  critic32.q2().init(rng);
  Bf16Scope scope;
  TanhGaussianPolicy<float> policy16(12, 3, {64, 64});
  TwinCritic<float> critic16(12, 3, {64, 64});
  ASSERT_TRUE(policy16.net().bf16());
  policy16.net().params() = policy32.net().params();
  critic16.q1().params() = critic32.q1().params();
  critic16.q2().params() = critic32.q2().params();
  const int batch = 96;
  const Matrix<float> x = random(rng, 12, batch), eps = random(rng, 3, batch);
  auto w32 = policy32.workspace(batch), w16 = policy16.workspace(batch);
  w32.eps = eps;
  w16.eps = eps;
  policy32.sample(x, w32);
  policy16.sample(x, w16);
  EXPECT_LT(relative_error(w16.action, w32.action), 4 * kUnit);
  EXPECT_LT(relative_error(w16.log_prob, w32.log_prob), 4 * kUnit);
  // The critic on the policy's actions, the MSE loss, and every gradient through both.
  auto c32 = critic32.workspace(batch), c16 = critic16.workspace(batch);
  critic32.forward(x, w32.action, c32);
  critic16.forward(x, w16.action, c16);
  EXPECT_LT(relative_error(c16.min_q, c32.min_q), 4 * kUnit);
  const Matrix<float> target = random(rng, 1, batch);
  Matrix<float> g32, g16;
  const float l32 = mse_loss<float>(critic32.q(0, c32), target, g32), l16 = mse_loss<float>(critic16.q(0, c16), target, g16);
  EXPECT_NEAR(l16, l32, 4 * kUnit * l32);
  for (auto* net : {&critic32.q1(), &critic16.q1()}) net->zero_grad();
  critic32.q1().backward(c32.input, g32, c32.q1, true);
  critic16.q1().backward(c16.input, g16, c16.q1, true);
  const Matrix<float> grads32 = critic32.q1().grads(), grads16 = critic16.q1().grads();
  EXPECT_LT(relative_error(grads16, grads32), 16 * kUnit);
  EXPECT_LT(relative_error(c16.q1.input_grad, c32.q1.input_grad), 16 * kUnit);
  // The actor's gradient through the critic's action gradient.
  Matrix<float> d = Matrix<float>::Constant(1, batch, -1.0f / batch), d_log_prob = Matrix<float>::Constant(1, batch, 0.2f / batch);
  const Matrix<float> da32 = critic32.action_gradient(0, d, c32), da16 = critic16.action_gradient(0, d, c16);
  EXPECT_LT(relative_error(da16, da32), 16 * kUnit);
  policy32.net().zero_grad();
  policy16.net().zero_grad();
  policy32.backward(x, da32, d_log_prob, w32);
  policy16.backward(x, da16, d_log_prob, w16);
  EXPECT_LT(relative_error(Matrix<float>(policy16.net().grads()), Matrix<float>(policy32.net().grads())), 16 * kUnit);
  // The weights' bf16 copy follows an update made through params().
  policy16.net().params().array() += 0.5f;
  policy32.net().params().array() += 0.5f;
  policy32.sample(x, w32);
  policy16.sample(x, w16);
  EXPECT_LT(relative_error(w16.action, w32.action), 4 * kUnit);
}

TEST(Bf16, CvaeLossStaysWithinBf16OfFp32) {
  POCE_SKIP_WITHOUT_BF16();
  Rng rng(4);
  Cvae<float> cvae32(12, 3, 6, {64, 64});
  cvae32.encoder().init(rng);
  cvae32.decoder().init(rng);
  Bf16Scope scope;
  Cvae<float> cvae16(12, 3, 6, {64, 64});
  cvae16.encoder().params() = cvae32.encoder().params();
  cvae16.decoder().params() = cvae32.decoder().params();
  const int batch = 80;
  const Matrix<float> state = random(rng, 12, batch), action = random(rng, 3, batch).array().tanh(), eps = random(rng, 6, batch);
  auto w32 = cvae32.workspace(batch), w16 = cvae16.workspace(batch);
  w32.eps = eps;
  w16.eps = eps;
  for (auto* c : {&cvae32, &cvae16}) {
    c->encoder().zero_grad();
    c->decoder().zero_grad();
  }
  const float l32 = cvae32.loss_and_backward(state, action, w32, 0.5f), l16 = cvae16.loss_and_backward(state, action, w16, 0.5f);
  EXPECT_NEAR(l16, l32, 4 * kUnit * std::fabs(l32));
  EXPECT_LT(relative_error(Matrix<float>(cvae16.decoder().grads()), Matrix<float>(cvae32.decoder().grads())), 16 * kUnit);
  EXPECT_LT(relative_error(Matrix<float>(cvae16.encoder().grads()), Matrix<float>(cvae32.encoder().grads())), 16 * kUnit);
}

}  // namespace
}  // namespace poce::nn

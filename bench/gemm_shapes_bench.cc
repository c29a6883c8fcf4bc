// Would wider GEMMs pay? bf16 GEMM throughput (oneDNN) at the shapes of one POCE update, for
// one critic head and for the twin heads side by side (output rows doubled: what merging the
// heads' layers into one GEMM would multiply), and the fixed cost of one execute. Prints, per
// shape, the GFLOP/s of each, the time the merged GEMM saves over the two separate ones, and
// for a weight operand the GFLOP/s with it packed once (PackedOperand, as nn/mlp.h runs them).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "nn/matmul.h"

using namespace poce::nn;

namespace {

// Best-of-`repeats` seconds of one GEMM C (m x n) = A (m x k) B (k x n), after a warm-up;
// with `packed`, A read from its packed copy.
double gemm_seconds(int m, int n, int k, bool trans_a, bool trans_b, GemmOutput output, int repeats, bool packed = false) {
  std::vector<uint16_t> a(static_cast<size_t>(m) * k, to_bf16(0.01f)), b(static_cast<size_t>(k) * n, to_bf16(0.02f));
  std::vector<float> c(static_cast<size_t>(m) * n), bias(m, 0.1f);
  std::vector<uint16_t> c16(c.size());
  PackedOperand packed_a(m, k, trans_a);
  packed_a.pack(a.data());
  Bf16Gemm gemm(m, n, k, trans_a, trans_b, output, packed ? &packed_a : nullptr);
  const uint16_t* a_read = gemm.reads_packed() ? packed_a.data() : a.data();
  auto run = [&] {
    if (output == GemmOutput::kBiasRelu) gemm.run(a_read, b.data(), c16.data(), bias.data());
    else gemm.run(a_read, b.data(), c.data(), bias.data());
  };
  run();
  double best = 1e9;
  for (int r = 0; r < repeats; ++r) {
    const auto start = std::chrono::steady_clock::now();
    run();
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bf16 GEMM throughput at POCE's shapes, one head against twin heads merged"};
  int repeats = 20, hidden = 256, input = 47;
  app.add_option("--repeats", repeats, "Timed runs per shape (best)")->capture_default_str();
  app.add_option("--hidden", hidden, "Hidden width of one head")->capture_default_str();
  app.add_option("--input", input, "Critic input size (state + M + action)")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  std::printf("oneDNN ISA: %s, one thread\n", matmul_isa().c_str());
  const double overhead = gemm_seconds(1, 1, 1, false, false, GemmOutput::kStore, 200 * repeats);
  std::printf("one execute of a 1x1x1 GEMM: %.2f us\n", overhead * 1e6);
  // The peak the other studies' shares are of (poce_update_bench's): a 256 x 2560 x 256 product.
  const double peak = 2.0 * 256 * 2560 * 256 / gemm_seconds(256, 2560, 256, false, false, GemmOutput::kStore, repeats) / 1e9;
  std::printf("bf16 GEMM peak (256x2560x256): %.0f GFLOP/s\n", peak);
  struct Shape {
    const char* name;
    int m, n, k;
    bool trans_a, trans_b;
    GemmOutput output;
    bool weights_a;  // A is a layer's weights, which the networks pack
  };
  std::printf("%-34s %10s %8s %10s %12s %12s %11s\n", "GEMM (m x n x k)", "one GF/s", "of peak", "twin GF/s", "2 x one us", "saved us",
              "packed GF/s");
  for (int n : {256, 2560}) {
    const Shape shapes[] = {{"first layer forward", hidden, n, input, false, false, GemmOutput::kBiasRelu, true},
                            {"hidden layer forward", hidden, n, hidden, false, false, GemmOutput::kBiasRelu, true},
                            {"hidden weight gradient", hidden, hidden, n, false, true, GemmOutput::kAccumulate, false},
                            {"hidden input gradient", hidden, n, hidden, true, false, GemmOutput::kStore, true},
                            // a one-output layer's forward, as nn/mlp.h multiplies it: transposed (y^T = X^T w^T)
                            {"output layer forward", n, 1, hidden, true, false, GemmOutput::kStore, false},
                            {"output weight gradient", 1, hidden, n, false, true, GemmOutput::kAccumulate, false}};
    for (const Shape& s : shapes) {
      const double one = gemm_seconds(s.m, s.n, s.k, s.trans_a, s.trans_b, s.output, repeats);
      const double twin = gemm_seconds(2 * s.m, s.n, s.k, s.trans_a, s.trans_b, s.output, repeats);
      const double flops = 2.0 * s.m * s.n * s.k;
      char label[80];
      std::snprintf(label, sizeof label, "%s %dx%dx%d", s.name, s.m, s.n, s.k);
      char packed[16] = "-";
      if (s.weights_a) std::snprintf(packed, sizeof packed, "%.0f", flops / gemm_seconds(s.m, s.n, s.k, s.trans_a, s.trans_b, s.output, repeats, true) / 1e9);
      std::printf("%-34s %10.0f %7.0f%% %10.0f %12.1f %12.1f %11s\n", label, flops / one / 1e9, 100 * flops / one / 1e9 / peak,
                  2 * flops / twin / 1e9, 2 * one * 1e6, (2 * one - twin) * 1e6, packed);
    }
  }
  return 0;
}

#include "nn/matmul.h"

#include <omp.h>

#include <atomic>
#include <string>
#include <dnnl.hpp>
#include <vector>

#include "shared/error.h"

namespace poce::nn {
namespace {

std::atomic<Precision> g_precision{Precision::kFp32};
std::atomic<uint64_t> g_gemm_runs[kGemmOutputs];

dnnl::engine& cpu_engine() {
  static dnnl::engine engine(dnnl::engine::kind::cpu, 0);
  return engine;
}

}  // namespace

std::string matmul_isa() {
  switch (dnnl::get_effective_cpu_isa()) {
    case dnnl::cpu_isa::avx512_core_amx: return "avx512_core_amx";
    case dnnl::cpu_isa::avx512_core_bf16: return "avx512_core_bf16";
    case dnnl::cpu_isa::avx512_core_vnni: return "avx512_core_vnni";
    case dnnl::cpu_isa::avx512_core: return "avx512_core";
    case dnnl::cpu_isa::avx2_vnni: return "avx2_vnni";
    case dnnl::cpu_isa::avx2: return "avx2";
    case dnnl::cpu_isa::avx: return "avx";
    case dnnl::cpu_isa::sse41: return "sse41";
    default: return "other";
  }
}

bool native_bf16() {
  const auto isa = dnnl::get_effective_cpu_isa();
  return isa == dnnl::cpu_isa::avx512_core_bf16 || isa == dnnl::cpu_isa::avx512_core_amx;
}

bool bf16_available() {
  static const bool available = [] {
    try {
      Bf16Gemm probe(1, 1, 1, false, false, GemmOutput::kStore);
      return true;
    } catch (const dnnl::error&) {  // no bf16 matmul implementation for this ISA
      return false;
    }
  }();
  return available;
}

Precision parse_precision(const std::string& flag) {
  if (flag == "fp32") return Precision::kFp32;
  if (flag == "bf16") {
    if (!bf16_available())
      throw Error("--precision bf16: oneDNN has no bf16 matrix multiply on this CPU (ISA " + matmul_isa() + "); use fp32 or auto");
    return Precision::kBf16;
  }
  if (flag == "auto") return native_bf16() ? Precision::kBf16 : Precision::kFp32;
  throw Error("--precision: unknown precision '" + flag + "' (known: fp32, bf16, auto)");
}

const char* precision_name(Precision p) { return p == Precision::kBf16 ? "bf16" : "fp32"; }
void set_default_precision(Precision p) { g_precision = p; }
Precision default_precision() { return g_precision; }

struct Bf16Gemm::State {
  dnnl::matmul primitive;
  dnnl::memory src, weights, dst, scratchpad, bias;
  std::string implementation;
  GemmOutput output = GemmOutput::kStore;
  dnnl::stream stream;
  dnnl_exec_arg_t args[5];
  int arg_count = 4;
};

Bf16Gemm::Bf16Gemm(int m, int n, int k, bool trans_a, bool trans_b, GemmOutput output) : state_(std::make_unique<State>()) {
  // Column-major C = op(A) op(B) is row-major C^T = op(B)^T op(A)^T: the destination is a
  // plain row-major ("ab") matrix, the layout oneDNN's fast kernels write, and a transposed
  // operand is only a transposed ("ba") source or weights, which they read as fast. C's row
  // bias is then a bias per column of C^T, broadcast over its rows.
  using dims = dnnl::memory::dims;
  using type = dnnl::memory::data_type;
  using tag = dnnl::memory::format_tag;
  const dnnl::memory::desc src(dims{n, k}, type::bf16, trans_b ? tag::ba : tag::ab),
      weights(dims{k, m}, type::bf16, trans_a ? tag::ba : tag::ab),
      dst(dims{n, m}, output == GemmOutput::kBiasRelu ? type::bf16 : type::f32, tag::ab),
      bias(dims{1, m}, type::f32, tag::ab);
  const bool biased = output == GemmOutput::kBias || output == GemmOutput::kBiasRelu;
  dnnl::primitive_attr attr;
  attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
  dnnl::post_ops ops;
  if (output == GemmOutput::kAccumulate) ops.append_sum(1.0f);
  if (output == GemmOutput::kBiasRelu) ops.append_eltwise(1.0f, dnnl::algorithm::eltwise_relu, 0.0f, 0.0f);
  attr.set_post_ops(ops);
  const dnnl::matmul::desc desc = biased ? dnnl::matmul::desc(src, weights, bias, dst) : dnnl::matmul::desc(src, weights, dst);
  const dnnl::matmul::primitive_desc pd(desc, attr, cpu_engine());
  State& s = *state_;
  s.primitive = dnnl::matmul(pd);
  s.src = dnnl::memory(src, cpu_engine(), nullptr);
  s.weights = dnnl::memory(weights, cpu_engine(), nullptr);
  s.dst = dnnl::memory(dst, cpu_engine(), nullptr);
  s.scratchpad = dnnl::memory(pd.scratchpad_desc(), cpu_engine());
  s.stream = dnnl::stream(cpu_engine());
  s.args[0] = {DNNL_ARG_SRC, s.src.get()};
  s.args[1] = {DNNL_ARG_WEIGHTS, s.weights.get()};
  s.args[2] = {DNNL_ARG_DST, s.dst.get()};
  s.args[3] = {DNNL_ARG_SCRATCHPAD, s.scratchpad.get()};
  if (biased) {
    s.bias = dnnl::memory(bias, cpu_engine(), nullptr);
    s.args[s.arg_count++] = {DNNL_ARG_BIAS, s.bias.get()};
  }
  s.implementation = pd.impl_info_str();
  s.output = output;
}

Bf16Gemm::~Bf16Gemm() = default;
Bf16Gemm::Bf16Gemm(Bf16Gemm&&) noexcept = default;
Bf16Gemm& Bf16Gemm::operator=(Bf16Gemm&&) noexcept = default;
const std::string& Bf16Gemm::implementation() const { return state_->implementation; }
uint64_t Bf16Gemm::runs(GemmOutput output) { return g_gemm_runs[static_cast<int>(output)]; }

void Bf16Gemm::run(const uint16_t* a, const uint16_t* b, float* c, const float* bias) {
  if (state_->output == GemmOutput::kBiasRelu) throw Error("Bf16Gemm::run: this GEMM writes bf16, and an fp32 destination was given");
  execute(a, b, c, bias);
}

void Bf16Gemm::run(const uint16_t* a, const uint16_t* b, uint16_t* c, const float* bias) {
  if (state_->output != GemmOutput::kBiasRelu) throw Error("Bf16Gemm::run: this GEMM writes fp32, and a bf16 destination was given");
  execute(a, b, c, bias);
}

void Bf16Gemm::execute(const uint16_t* a, const uint16_t* b, void* c, const float* bias) {
  // Each calling thread multiplies on its own core: threads run independent networks
  // (shared/workers.h), so oneDNN's OpenMP must not split one GEMM across them too.
  thread_local const bool single = (omp_set_num_threads(1), true);
  (void)single;
  State& s = *state_;
  ++g_gemm_runs[static_cast<int>(s.output)];
  s.src.set_data_handle(const_cast<uint16_t*>(b));
  s.weights.set_data_handle(const_cast<uint16_t*>(a));
  s.dst.set_data_handle(c);
  if (s.arg_count == 5) {
    if (bias == nullptr) throw Error("Bf16Gemm::run: this GEMM adds a bias, and none was given");
    s.bias.set_data_handle(const_cast<float*>(bias));
  }
  const dnnl_status_t status = dnnl_primitive_execute(s.primitive.get(), s.stream.get(), s.arg_count, s.args);
  if (status != dnnl_success) throw Error("oneDNN matmul failed (status " + std::to_string(static_cast<int>(status)) + ")");
}

}  // namespace poce::nn

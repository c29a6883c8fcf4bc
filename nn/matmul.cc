#include "nn/matmul.h"

#include <omp.h>

#include <atomic>
#include <string>
#include <dnnl.hpp>
#include <vector>

#include "nn/bf16_kernels.h"
#include "shared/error.h"

namespace poce::nn {
namespace {

std::atomic<Precision> g_precision{Precision::kFp32};
std::atomic<uint64_t> g_gemm_runs[kGemmOutputs];

dnnl::engine& cpu_engine() {
  static dnnl::engine engine(dnnl::engine::kind::cpu, 0);
  return engine;
}

// Each calling thread multiplies on its own core: threads run independent networks
// (shared/workers.h), so oneDNN's OpenMP must not split their work across the cores too
// (nor start a team that then spins on the other core).
void one_omp_thread_here() {
  thread_local const bool single = (omp_set_num_threads(1), true);
  (void)single;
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

namespace kernels {
namespace {
std::atomic<int> g_kernels{-1};  // -1: not set, available()
}  // namespace
bool available() {
  static const bool avx512_bf16_without_amx = dnnl::get_effective_cpu_isa() == dnnl::cpu_isa::avx512_core_bf16;
  return avx512_bf16_without_amx;
}
bool enabled() {
  const int set = g_kernels;
  return set < 0 ? available() : set == 1;
}
void set_enabled(bool on) {
  if (on && !available()) throw Error("bf16 kernels: this CPU's oneDNN ISA is " + matmul_isa() + ", not avx512_core_bf16");
  g_kernels = on ? 1 : 0;
}
}  // namespace kernels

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

namespace {
using dims = dnnl::memory::dims;
using type = dnnl::memory::data_type;
using tag = dnnl::memory::format_tag;

// Column-major C = op(A) op(B) is row-major C^T = op(B)^T op(A)^T: A is oneDNN's k x m weights.
dnnl::memory::desc plain_weights(int m, int k, bool trans_a) { return {dims{k, m}, type::bf16, trans_a ? tag::ba : tag::ab}; }

std::atomic<uint64_t> g_packs{0};
thread_local bool t_inside_onednn = false;

// Runs a primitive through oneDNN's C call (the C++ one builds an argument map per call),
// flagged for the allocation tests: what oneDNN allocates inside is its own.
void execute(const dnnl::primitive& primitive, const dnnl::stream& stream, int count, const dnnl_exec_arg_t* args, const char* what) {
  t_inside_onednn = true;
  const dnnl_status_t status = dnnl_primitive_execute(primitive.get(), stream.get(), count, args);
  t_inside_onednn = false;
  if (status != dnnl_success) throw Error(std::string("oneDNN ") + what + " failed (status " + std::to_string(static_cast<int>(status)) + ")");
}

}  // namespace

bool inside_onednn_execute() { return t_inside_onednn; }

struct PackedOperand::State {
  dnnl::memory plain, packed;
  dnnl::reorder reorder;
  dnnl::stream stream;
  dnnl_exec_arg_t args[2];
  std::vector<uint16_t> ours;  // our kernels' layout of a W^T: packed by kernels::pack_transposed, no oneDNN objects
  int rows = 0, cols = 0;      // W's
  State(const dnnl::memory::desc& plain_desc, const dnnl::memory::desc& packed_desc)
      : plain(plain_desc, cpu_engine(), nullptr),
        packed((one_omp_thread_here(), packed_desc), cpu_engine()),  // oneDNN zeroes a blocked layout's padding in parallel
        reorder(plain, packed),
        stream(cpu_engine()),
        args{{DNNL_ARG_FROM, plain.get()}, {DNNL_ARG_TO, packed.get()}} {}
  State(int rows, int cols) : ours(kernels::packed_size(cols, rows)), rows(rows), cols(cols) {}
};

PackedOperand::PackedOperand(int m, int k, bool trans_a, bool ours) {
  if (ours) {  // A = W^T for a k x m W: the input gradient's, the one our kernels multiply
    if (!trans_a) throw Error("PackedOperand: our kernels' layout is for a transposed A");
    state_ = std::make_unique<State>(k, m);
    return;
  }
  // The layout oneDNN's matmul picks for these weights when free to (any batch: the same one)
  const dnnl::memory::desc src(dims{256, k}, type::bf16, tag::ab), weights(dims{k, m}, type::bf16, tag::any), dst(dims{256, m}, type::f32, tag::ab);
  const dnnl::matmul::primitive_desc pd(dnnl::matmul::desc(src, weights, dst), cpu_engine());
  state_ = std::make_unique<State>(plain_weights(m, k, trans_a), pd.weights_desc());
}
PackedOperand::~PackedOperand() = default;
PackedOperand::PackedOperand(const PackedOperand& other)
    : state_(other.state_->ours.empty() ? std::make_unique<State>(other.state_->plain.get_desc(), other.state_->packed.get_desc())
                                        : std::make_unique<State>(other.state_->rows, other.state_->cols)) {}
PackedOperand& PackedOperand::operator=(const PackedOperand& other) { return *this = PackedOperand(other); }
PackedOperand::PackedOperand(PackedOperand&&) noexcept = default;
PackedOperand& PackedOperand::operator=(PackedOperand&&) noexcept = default;

void PackedOperand::pack(const uint16_t* a) {
  State& s = *state_;
  ++g_packs;
  if (!s.ours.empty()) {
    kernels::pack_transposed(a, s.rows, s.cols, s.ours.data());
    return;
  }
  one_omp_thread_here();
  s.plain.set_data_handle(const_cast<uint16_t*>(a));
  execute(s.reorder, s.stream, 2, s.args, "reorder");
}
const uint16_t* PackedOperand::data() const {
  return state_->ours.empty() ? static_cast<const uint16_t*>(state_->packed.get_data_handle()) : state_->ours.data();
}
uint64_t PackedOperand::packs() { return g_packs; }

struct Bf16Gemm::State {
  dnnl::matmul primitive;
  dnnl::memory src, weights, dst, scratchpad, bias;
  std::string implementation;
  GemmOutput output = GemmOutput::kStore;
  dnnl::stream stream;
  dnnl_exec_arg_t args[5];
  int arg_count = 4;
  bool packed_a = false;
};

Bf16Gemm::Bf16Gemm(int m, int n, int k, bool trans_a, bool trans_b, GemmOutput output, const PackedOperand* packed)
    : state_(std::make_unique<State>()) {
  // Column-major C = op(A) op(B) is row-major C^T = op(B)^T op(A)^T: the destination is a
  // plain row-major ("ab") matrix, the layout oneDNN's fast kernels write, and a transposed
  // operand is only a transposed ("ba") source or weights, which they read as fast. C's row
  // bias is then a bias per column of C^T, broadcast over its rows.
  const dnnl::memory::desc src(dims{n, k}, type::bf16, trans_b ? tag::ba : tag::ab), plain = plain_weights(m, k, trans_a),
      dst(dims{n, m}, output == GemmOutput::kBiasRelu ? type::bf16 : type::f32, tag::ab),
      bias(dims{1, m}, type::f32, tag::ab);
  if (packed != nullptr && (!packed->state_->ours.empty() || packed->state_->plain.get_desc() != plain))
    throw Error("Bf16Gemm: the packed A has another shape or our kernels' layout");
  const bool biased = output == GemmOutput::kBias || output == GemmOutput::kBiasRelu;
  dnnl::primitive_attr attr;
  attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
  dnnl::post_ops ops;
  if (output == GemmOutput::kAccumulate) ops.append_sum(1.0f);
  if (output == GemmOutput::kBiasRelu) ops.append_eltwise(1.0f, dnnl::algorithm::eltwise_relu, 0.0f, 0.0f);
  attr.set_post_ops(ops);
  const auto make = [&](const dnnl::memory::desc& weights) {
    const dnnl::matmul::desc desc = biased ? dnnl::matmul::desc(src, weights, bias, dst) : dnnl::matmul::desc(src, weights, dst);
    return dnnl::matmul::primitive_desc(desc, attr, cpu_engine());
  };
  State& s = *state_;
  dnnl::matmul::primitive_desc pd;
  if (packed != nullptr) {
    try {
      pd = make(packed->state_->packed.get_desc());
      s.packed_a = true;
    } catch (const dnnl::error&) {  // no kernel of this form reads that layout: the plain A then
    }
  }
  if (!s.packed_a) pd = make(plain);
  const dnnl::memory::desc weights = pd.weights_desc();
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
bool Bf16Gemm::reads_packed() const { return state_->packed_a; }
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
  one_omp_thread_here();
  State& s = *state_;
  ++g_gemm_runs[static_cast<int>(s.output)];
  s.src.set_data_handle(const_cast<uint16_t*>(b));
  s.weights.set_data_handle(const_cast<uint16_t*>(a));
  s.dst.set_data_handle(c);
  if (s.arg_count == 5) {
    if (bias == nullptr) throw Error("Bf16Gemm::run: this GEMM adds a bias, and none was given");
    s.bias.set_data_handle(const_cast<float*>(bias));
  }
  poce::nn::execute(s.primitive, s.stream, s.arg_count, s.args, "matmul");
}

}  // namespace poce::nn

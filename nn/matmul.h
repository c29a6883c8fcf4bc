#pragma once
// The network core's matrix engine choice: Eigen fp32 GEMMs, or oneDNN matmul primitives with
// bf16 inputs and fp32 accumulation and output (AMX or AVX-512 BF16 where the CPU has them).
// Everything outside the GEMMs stays fp32 either way.
#include <bit>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace poce::nn {

enum class Precision { kFp32, kBf16 };

// oneDNN's effective ISA, e.g. "avx512_core_bf16" or "avx512_core_amx".
std::string matmul_isa();
// Whether that ISA multiplies bf16 natively (AVX-512 BF16 or AMX).
bool native_bf16();
// Whether oneDNN multiplies bf16 on this CPU at all (natively, or emulated on AVX-512; not on AVX2).
bool bf16_available();
// "fp32", "bf16" or "auto" (bf16 where native_bf16(), else fp32); throws naming --precision,
// also for bf16 where !bf16_available().
Precision parse_precision(const std::string& flag);
const char* precision_name(Precision precision);

// The precision networks built from now on use (process-wide; fp32 unless set).
void set_default_precision(Precision precision);
Precision default_precision();

// x rounded to the nearest bf16 (ties to even; NaN stays NaN), as oneDNN converts.
// Branch-free and inline, so that loops over it vectorise.
inline uint16_t to_bf16(float x) {
  const uint32_t bits = std::bit_cast<uint32_t>(x);
  const uint32_t rounded = (bits + 0x7fffu + ((bits >> 16) & 1u)) >> 16, quiet_nan = (bits >> 16) | 0x40u;
  return static_cast<uint16_t>((bits & 0x7fffffffu) > 0x7f800000u ? quiet_nan : rounded);
}
inline void to_bf16(const float* x, uint16_t* out, size_t n) {
  for (size_t i = 0; i < n; ++i) out[i] = to_bf16(x[i]);
}
inline float from_bf16(uint16_t x) { return std::bit_cast<float>(static_cast<uint32_t>(x) << 16); }

// What a GEMM does with its product P: C = P, C += P, C = P + bias (one fp32 bias per row of
// C), or C = max(P + bias, 0) rounded to bf16 (a hidden layer's output, which only the next
// layer reads, as bf16). Bias and ReLU run inside oneDNN's kernel (its post-ops), so C is
// written once instead of once per pass; the last form writes it at half the bytes.
enum class GemmOutput { kStore, kAccumulate, kBias, kBiasRelu };
inline constexpr int kGemmOutputs = 4;

// A GEMM's A operand (a weight matrix that many GEMMs multiply between two changes) in the
// blocked layout oneDNN's kernels read, so that its operand copy runs once per change instead
// of in every GEMM; or, `ours` (a transposed A only), in the packed layout of our kernels
// (nn/bf16_kernels.h). The layout depends on A's shape only, not on the batch.
class PackedOperand {
 public:
  PackedOperand(int m, int k, bool trans_a, bool ours = false);  // A as Bf16Gemm takes it: m x k (k x m when trans_a)
  ~PackedOperand();
  PackedOperand(const PackedOperand& other);  // the same layout, a buffer of its own
  PackedOperand& operator=(const PackedOperand& other);
  PackedOperand(PackedOperand&&) noexcept;
  PackedOperand& operator=(PackedOperand&&) noexcept;
  void pack(const uint16_t* a);  // from A's plain column-major bf16 values
  const uint16_t* data() const;  // what a Bf16Gemm that reads_packed() takes as A
  static uint64_t packs();  // pack() calls so far of all packed operands

 private:
  friend class Bf16Gemm;
  struct State;
  std::unique_ptr<State> state_;
};

// Whether this thread is inside a oneDNN execute (the allocation tests count what is ours).
bool inside_onednn_execute();

// P = op(A) op(B) on column-major buffers: A holds m x k (k x m when trans_a, op(A) = A^T),
// B holds k x n (n x k when trans_b), both bf16; C is fp32 (bf16 for kBiasRelu). The
// primitive and its scratchpad are made once; run() allocates nothing of ours (oneDNN's
// execute itself makes a few small bookkeeping allocations: README, "Matrix engines").
class Bf16Gemm {
 public:
  // With `packed` (of A's shape), A comes in its layout where reads_packed(): a PackedOperand's data().
  Bf16Gemm(int m, int n, int k, bool trans_a, bool trans_b, GemmOutput output, const PackedOperand* packed = nullptr);
  ~Bf16Gemm();
  Bf16Gemm(Bf16Gemm&&) noexcept;
  Bf16Gemm& operator=(Bf16Gemm&&) noexcept;
  // `bias` (m fp32 values) only for GemmOutput::kBias and kBiasRelu.
  void run(const uint16_t* a, const uint16_t* b, float* c, const float* bias = nullptr);
  // The kBiasRelu form, whose C is bf16.
  void run(const uint16_t* a, const uint16_t* b, uint16_t* c, const float* bias);
  const std::string& implementation() const;  // oneDNN's kernel, e.g. "brg:avx512_core_bf16"
  bool reads_packed() const;  // false where no kernel of this form reads the packed layout: A plain
  // run() calls so far of all GEMMs with this output.
  static uint64_t runs(GemmOutput output);

 private:
  struct State;
  void execute(const uint16_t* a, const uint16_t* b, void* c, const float* bias);
  std::unique_ptr<State> state_;
};

}  // namespace poce::nn

#pragma once
// Dense layers and multilayer perceptrons with explicit forward and backward passes.
//
// Layout: feature-major. A batch is a (features x batch) column-major matrix, so each sample
// is one contiguous column, a layer is one GEMM Y = W X (+ b per column), and drawing N
// actions per state just appends columns. Parameters of a network live in one flat vector
// (weights and biases of every layer, views into it), which makes Adam, gradient clipping,
// Polyak averaging and checkpoints single loops over contiguous memory.
#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "shared/error.h"
#include "shared/rng.h"
#include "nn/bf16_kernels.h"
#include "nn/eigen.h"
#include "nn/matmul.h"

namespace poce::nn {

template <typename S>
using Matrix = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
template <typename S>
using Vector = Eigen::Matrix<S, Eigen::Dynamic, 1>;
template <typename S>
using MatrixRef = Eigen::Ref<const Matrix<S>>;

enum class Activation { kNone, kRelu, kTanh };

template <typename S>
class Mlp {
 public:
  // Activations of one batch size, allocated once and reused by every call.
  struct Workspace {
    int batch = 0;
    std::vector<Matrix<S>> out;    // out[l]: layer l's output after its activation (bf16 networks: the last only)
    std::vector<Matrix<S>> delta;  // delta[l]: dL/d(pre-activation) of layer l
    Matrix<S> input_grad;          // dL/dx
    // The bf16 path: each layer's input and the deltas rounded to bf16, and the GEMMs made
    // for this batch size. With our kernels (nn/bf16_kernels.h) for the backward, the deltas
    // are in its columns layout (leading dimension even(rows)) and its pairs layout, and
    // oneDNN's GEMMs are the forward's only.
    struct LowPrecision {
      std::vector<std::vector<uint16_t>> input;
      std::vector<uint16_t> delta[2], delta_pairs[2];  // layer l's bf16 delta in [l % 2]: the layer below's is made while l's is read
      std::vector<uint16_t> output_delta;  // a one-output network's top delta, read by the layer below
      std::vector<float> scratch;          // our weight gradients' chunks
      std::vector<Bf16Gemm> forward, weight_grad, input_grad;
      // Above the first layer, dX = W^T delta runs input_grad_block() columns at a time (the
      // last block in input_grad_tail), each masked while it is still in cache.
      std::vector<std::optional<Bf16Gemm>> input_grad_tail;
    };
    std::shared_ptr<LowPrecision> bf16;
  };

  // sizes = {inputs, hidden..., outputs}; hidden layers use `hidden` (ReLU unless said), the
  // last `output`. Float networks multiply at default_precision() (bf16 only with ReLU hidden
  // layers, which the bf16 GEMM applies itself); double ones (the gradient checks) in fp64.
  explicit Mlp(std::vector<int> sizes, Activation output = Activation::kNone, Activation hidden = Activation::kRelu)
      : sizes_(std::move(sizes)),
        output_(output),
        hidden_(hidden),
        bf16_(std::is_same_v<S, float> && default_precision() == Precision::kBf16 && hidden == Activation::kRelu),
        one_output_(bf16_ && sizes_.size() >= 2 && sizes_.back() == 1),
        // our backward where it is the faster: no layer over 128 wide (the public configuration's
        // 256- and 750-wide updates ran 3-5% slower on it: experiments/update-speed), a one-output top above a hidden layer
        kernels_(bf16_ && kernels::enabled() && *std::max_element(sizes_.begin(), sizes_.end()) <= kKernelsWidest && (!one_output_ || sizes_.size() > 2)) {
    if (sizes_.size() < 2) throw Error("an MLP needs at least an input and an output size");
    size_t total = 0;
    for (size_t l = 0; l + 1 < sizes_.size(); ++l) {
      weight_offset_.push_back(total);
      total += static_cast<size_t>(sizes_[l]) * sizes_[l + 1];
      bias_offset_.push_back(total);
      total += sizes_[l + 1];
    }
    params_ = Vector<S>::Zero(total);
    grads_ = Vector<S>::Zero(total);
    if (bf16_) {
      low_.values.resize(total);
      for (int l = 0; l < layers(); ++l) {
        if (one_output_ && l + 1 == layers()) break;  // its forward multiplies the batch as A; no input gradient
        low_.forward.emplace_back(sizes_[l + 1], sizes_[l], false);
        low_.input_grad.emplace_back(sizes_[l], sizes_[l + 1], true, kernels_);
      }
      low_.input_grad_current.assign(low_.input_grad.size(), false);
    }
  }

  // PyTorch's nn.Linear default: weights and biases uniform in +-1/sqrt(fan_in).
  void init(Rng& rng) {
    for (int l = 0; l < layers(); ++l) {
      const double bound = 1.0 / std::sqrt(static_cast<double>(sizes_[l]));
      auto w = weight(l);
      for (Eigen::Index i = 0; i < w.size(); ++i) w.data()[i] = static_cast<S>(rng.uniform(-bound, bound));
      auto b = bias(l);
      for (Eigen::Index i = 0; i < b.size(); ++i) b[i] = static_cast<S>(rng.uniform(-bound, bound));
    }
  }

  int layers() const { return static_cast<int>(sizes_.size()) - 1; }
  int inputs() const { return sizes_.front(); }
  int outputs() const { return sizes_.back(); }
  const std::vector<int>& sizes() const { return sizes_; }
  Vector<S>& params() {
    low_.stale = true;  // whoever may write the weights makes the bf16 copy stale
    return params_;
  }
  const Vector<S>& params() const { return params_; }
  Vector<S>& grads() { return grads_; }
  void zero_grad() { grads_.setZero(); }
  bool bf16() const { return bf16_; }
  bool own_kernels() const { return kernels_; }  // bf16 through nn/bf16_kernels.h rather than oneDNN
  Activation hidden_activation() const { return hidden_; }

  Eigen::Map<Matrix<S>> weight(int l) {
    low_.stale = true;
    return {params_.data() + weight_offset_[l], sizes_[l + 1], sizes_[l]};
  }
  Eigen::Map<const Matrix<S>> weight(int l) const { return {params_.data() + weight_offset_[l], sizes_[l + 1], sizes_[l]}; }
  Eigen::Map<Vector<S>> bias(int l) { return {params_.data() + bias_offset_[l], sizes_[l + 1]}; }
  Eigen::Map<const Vector<S>> bias(int l) const { return {params_.data() + bias_offset_[l], sizes_[l + 1]}; }
  Eigen::Map<Matrix<S>> weight_grad(int l) { return {grads_.data() + weight_offset_[l], sizes_[l + 1], sizes_[l]}; }
  Eigen::Map<Vector<S>> bias_grad(int l) { return {grads_.data() + bias_offset_[l], sizes_[l + 1]}; }

  Workspace workspace(int batch) const {
    Workspace ws;
    ws.batch = batch;
    for (int l = 0; l < layers(); ++l) {
      // bf16: a hidden layer's output exists only as the next layer's bf16 input
      const bool kept = !bf16_ || l + 1 == layers();
      ws.out.emplace_back(kept ? sizes_[l + 1] : 0, kept ? batch : 0);
      ws.delta.emplace_back(sizes_[l + 1], batch);
    }
    ws.input_grad.resize(sizes_[0], batch);
    if (bf16_) {
      ws.bf16 = std::make_shared<typename Workspace::LowPrecision>();
      auto& b = *ws.bf16;
      int widest = 0;
      size_t scratch = 0;
      for (int l = 0; l < layers(); ++l) {
        const int in = sizes_[l], out = sizes_[l + 1];
        widest = std::max(widest, out);
        b.input.emplace_back(static_cast<size_t>(in) * batch);
        // A one-row forward as oneDNN's N = 1 runs on one lane of sixteen; transposed, y^T = X^T w^T,
        // it vectorises over the batch: the same bits, twice as fast (the bias added after it).
        const bool packed = !(one_output_ && l + 1 == layers());
        if (!packed) b.forward.emplace_back(batch, 1, in, true, false, GemmOutput::kStore);
        else b.forward.emplace_back(out, batch, in, false, false, l + 1 < layers() ? GemmOutput::kBiasRelu : GemmOutput::kBias, &low_.forward[l]);  // Y = W X + b
        if (kernels_) {
          scratch = std::max(scratch, kernels::weight_grad_scratch(out, in));
          continue;
        }
        b.weight_grad.emplace_back(out, in, batch, false, true, GemmOutput::kAccumulate);  // dW += delta X^T
        const int block = input_grad_block(l, batch), tail = batch % block;  // dX = W^T delta
        const PackedOperand* w_t = packed ? &low_.input_grad[l] : nullptr;
        b.input_grad.emplace_back(in, block, out, true, false, GemmOutput::kStore, w_t);
        b.input_grad_tail.emplace_back();
        if (tail > 0) b.input_grad_tail.back().emplace(in, tail, out, true, false, GemmOutput::kStore, w_t);
      }
      // our kernels: the deltas in columns with an even leading dimension, and in pairs
      const int delta_rows = kernels_ ? kernels::even(widest) : widest;
      for (auto& delta : b.delta) delta.resize(static_cast<size_t>(delta_rows) * batch);
      if (kernels_)
        for (auto& pairs : b.delta_pairs) pairs.resize(kernels::pairs_size(widest, batch));
      b.scratch.resize(scratch);
      if (one_output_) b.output_delta.resize(kernels_ ? kernels::even(batch) : batch);
    }
    return ws;
  }

  // x: (inputs x batch). Returns the (outputs x batch) result, held in `ws`.
  const Matrix<S>& forward(const MatrixRef<S>& x, Workspace& ws) const {
    check_batch(x, ws);
    if constexpr (std::is_same_v<S, float>)
      if (bf16_) return forward_bf16(x, ws);
    for (int l = 0; l < layers(); ++l) {
      Matrix<S>& y = ws.out[l];
      if (l == 0) y.noalias() = weight(l) * x;
      else y.noalias() = weight(l) * ws.out[l - 1];
      y.colwise() += bias(l);
      activate(l, y);
    }
    return ws.out.back();
  }

  // dy: dL/d(output) for the batch of the last forward(x, ws). Adds parameter gradients;
  // with `input_grad`, also leaves dL/dx in ws.input_grad.
  void backward(const MatrixRef<S>& x, const MatrixRef<S>& dy, Workspace& ws, bool input_grad = false) {
    const int last = layers() - 1;
    ws.delta[last] = dy;
    derivative(last, ws.out[last], ws.delta[last]);
    if constexpr (std::is_same_v<S, float>) {
      if (bf16_) {
        for (int l = last; l >= 0; --l) backward_bf16(l, ws, input_grad);
        return;
      }
    }
    for (int l = last; l >= 0; --l) {
      if (l == 0) weight_grad(l).noalias() += ws.delta[l] * x.transpose();
      else weight_grad(l).noalias() += ws.delta[l] * ws.out[l - 1].transpose();
      bias_grad(l) += ws.delta[l].rowwise().sum();
      if (l > 0) {
        ws.delta[l - 1].noalias() = weight(l).transpose() * ws.delta[l];
        derivative(l - 1, ws.out[l - 1], ws.delta[l - 1]);
      } else if (input_grad) {
        ws.input_grad.noalias() = weight(0).transpose() * ws.delta[0];
      }
    }
  }

  // Multiply-adds of one forward pass per sample (backward costs twice that).
  double flops_per_sample() const {
    double f = 0;
    for (int l = 0; l < layers(); ++l) f += 2.0 * sizes_[l] * sizes_[l + 1];
    return f;
  }

 private:
  // The forward pass with bf16 GEMMs: the input rounded to bf16, each hidden layer's GEMM
  // adding bias and ReLU and writing bf16 straight into the next layer's input (kept for the
  // weight gradient), the output activation here.
  const Matrix<S>& forward_bf16(const MatrixRef<S>& x, Workspace& ws) const {
    sync_low_precision();
    auto& b = *ws.bf16;
    const Eigen::Index in = sizes_[0];
    if (x.outerStride() == in) {  // contiguous: one pass, so that no column ends in a scalar tail
      to_bf16(x.data(), b.input[0].data(), static_cast<size_t>(x.size()));
    } else {
      for (Eigen::Index j = 0; j < x.cols(); ++j) to_bf16(x.col(j).data(), b.input[0].data() + j * in, static_cast<size_t>(in));
    }
    for (int l = 0; l < layers(); ++l) {
      const uint16_t* w = low_.values.data() + weight_offset_[l];
      const float* bias_l = params_.data() + bias_offset_[l];
      if (b.forward[l].reads_packed()) w = low_.forward[l].data();  // packed by sync_low_precision
      if (l + 1 < layers()) {
        b.forward[l].run(w, b.input[l].data(), b.input[l + 1].data(), bias_l);
      } else if (one_output_) {
        b.forward[l].run(b.input[l].data(), w, ws.out[l].data());
        ws.out[l].array() += *bias_l;  // the one fp32 add oneDNN's bias post-op makes
      } else {
        b.forward[l].run(w, b.input[l].data(), ws.out[l].data(), bias_l);
      }
    }
    activate(layers() - 1, ws.out.back());
    return ws.out.back();
  }
  // Layer l's backward with bf16 GEMMs: the weight gradient from the bf16 input saved by
  // forward and l's bf16 delta, then the delta (or dL/dx) below, each block of its columns
  // masked (mask_round_sum) as soon as it is written. Only the top layer's delta, and the one
  // below a one-output top (an outer product w^T delta, formed in the pass: the same exact
  // products its k = 1 GEMM wrote), have no GEMM above them that masks them.
  void backward_bf16(int l, Workspace& ws, bool input_grad) {
    if (kernels_) return backward_kernels(l, ws, input_grad);
    auto& b = *ws.bf16;
    const int last = layers() - 1;
    const bool top = one_output_ && l == last;
    if (l == last || (one_output_ && l + 1 == last)) mask_round_sum(l, ws, 0, ws.batch);
    const uint16_t* delta16 = top ? b.output_delta.data() : b.delta[l % 2].data();
    b.weight_grad[l].run(delta16, b.input[l].data(), weight_grad(l).data());
    if (l > 0 && !top) {
      const int block = input_grad_block(l, ws.batch), rows = sizes_[l], out = sizes_[l + 1];
      for (int j = 0; j < ws.batch; j += block) {
        Bf16Gemm& gemm = j + block <= ws.batch ? b.input_grad[l] : *b.input_grad_tail[l];
        gemm.run(input_grad_weights(l, gemm), delta16 + static_cast<size_t>(j) * out, ws.delta[l - 1].data() + static_cast<size_t>(j) * rows);
        mask_round_sum(l - 1, ws, j, std::min(j + block, ws.batch));
      }
    } else if (l == 0 && input_grad) {
      b.input_grad[0].run(input_grad_weights(0, b.input_grad[0]), delta16, ws.input_grad.data());
    }
  }
  // Layer l's backward with our kernels: the top's delta rounded (a one-output top's, and the
  // layer below's outer product, by mask_round_sum and outer_masked), the weight gradient (its
  // input interleaved a chunk at a time), and the delta below with its mask, rounding and bias
  // sum in the product's stores.
  void backward_kernels(int l, Workspace& ws, bool input_grad) {
    auto& b = *ws.bf16;
    const int last = layers() - 1, batch = ws.batch, in = sizes_[l], out = sizes_[l + 1];
    const bool top = one_output_ && l == last;
    float* bias_grad_below = l > 0 ? grads_.data() + bias_offset_[l - 1] : nullptr;
    if (top) {
      mask_round_sum(l, ws, 0, batch);
      kernels::weight_grad_one_output(b.input[l].data(), in, in, b.output_delta.data(), batch, weight_grad(l).data(), b.scratch.data());
      if (l > 0)
        kernels::outer_masked(low_.values.data() + weight_offset_[l], in, b.output_delta.data(), batch, b.input[l].data(), in,
                              b.delta[(l - 1) % 2].data(), kernels::even(in), b.delta_pairs[(l - 1) % 2].data(), bias_grad_below);
      return;
    }
    const uint16_t *delta = b.delta[l % 2].data(), *delta_pairs = b.delta_pairs[l % 2].data();
    if (l == last) {  // the output's delta (its derivative already in), rounded, and its bias gradient
      kernels::round_fp32(ws.delta[l].data(), out, out, batch, b.delta[l % 2].data(), kernels::even(out), b.delta_pairs[l % 2].data());
      Eigen::Map<Vector<S>> bias_grad_l(grads_.data() + bias_offset_[l], out);
      for (int j = 0; j < batch; ++j) bias_grad_l += ws.delta[l].col(j);
    }
    kernels::weight_grad(delta_pairs, out, b.input[l].data(), in, in, batch, weight_grad(l).data(), b.scratch.data());
    if (l > 0) {
      kernels::input_grad_masked(packed_input_grad_weights(l), in, out, delta, kernels::even(out), batch, b.input[l].data(), in,
                                 b.delta[(l - 1) % 2].data(), kernels::even(in), b.delta_pairs[(l - 1) % 2].data(), bias_grad_below);
    } else if (input_grad) {
      kernels::input_grad(packed_input_grad_weights(0), in, out, delta, kernels::even(out), batch, ws.input_grad.data());
    }
  }
  // Columns per block of layer l's input gradient: about 256 KiB of its fp32 output, which
  // stays in L2 for the mask pass that reads it (the first layer's, which no pass reads, whole).
  int input_grad_block(int l, int batch) const { return l == 0 ? batch : std::clamp(kBlockFloats / sizes_[l] / 16 * 16, 16, batch); }
  // The W^T that `gemm` (layer l's input gradient) reads: plain, or packed on its first use
  // since the weights changed (a target network, never run backward, packs none).
  const uint16_t* input_grad_weights(int l, const Bf16Gemm& gemm) {
    return gemm.reads_packed() ? packed_input_grad_weights(l) : low_.values.data() + weight_offset_[l];
  }
  const uint16_t* packed_input_grad_weights(int l) {
    if (!low_.input_grad_current[l]) {
      low_.input_grad[l].pack(low_.values.data() + weight_offset_[l]);
      low_.input_grad_current[l] = true;
    }
    return low_.input_grad[l].data();
  }
  // One pass over columns [begin, end) of delta[l]: a hidden layer's ReLU mask (the top
  // layer's derivative is already in), the bf16 copy the GEMMs read, the bias gradient.
  void mask_round_sum(int l, Workspace& ws, Eigen::Index begin, Eigen::Index end) {
    auto& b = *ws.bf16;
    const int last = layers() - 1;
    const bool relu = l < last, top = one_output_ && l == last, below_top = one_output_ && l + 1 == last;
    const Eigen::Index rows = ws.delta[l].rows();
    const S* delta = ws.delta[l].data();
    // the ReLU's bf16 output, read as int16: > 0 where its sign bit and value are not 0
    const int16_t* y = relu ? reinterpret_cast<const int16_t*>(b.input[l + 1].data()) : nullptr;
    uint16_t* delta16 = top ? b.output_delta.data() : b.delta[l % 2].data();
    S* bias_grad_l = grads_.data() + bias_offset_[l];
    if (below_top) {
      const uint16_t* w_top = low_.values.data() + weight_offset_[last];
      for (Eigen::Index j = begin; j < end; ++j) {
        const S d_top = from_bf16(b.output_delta[j]);
        for (Eigen::Index i = 0, k = j * rows; i < rows; ++i, ++k) {
          const S d = y[k] > 0 ? from_bf16(w_top[i]) * d_top : S(0);
          delta16[k] = to_bf16(d);
          bias_grad_l[i] += d;
        }
      }
    } else {
      for (Eigen::Index j = begin; j < end; ++j)
        for (Eigen::Index i = 0, k = j * rows; i < rows; ++i, ++k) {
          const S d = !relu || y[k] > 0 ? delta[k] : S(0);
          delta16[k] = to_bf16(d);  // only the bf16 copy is read after this
          bias_grad_l[i] += d;
        }
    }
  }
  // Rounds the weights to bf16 (and packs them for the forward GEMMs; input_grad_weights packs
  // the backward's on first use) once after each change (an optimiser step, a Polyak update, a load), not
  // per use; a lock because one network may run forward on several threads.
  void sync_low_precision() const {
    std::lock_guard<std::mutex> hold(low_.lock);
    if (!low_.stale) return;
    for (int l = 0; l < layers(); ++l)
      for (size_t i = weight_offset_[l]; i < bias_offset_[l]; ++i) low_.values[i] = to_bf16(static_cast<float>(params_[i]));
    for (size_t l = 0; l < low_.forward.size(); ++l) low_.forward[l].pack(low_.values.data() + weight_offset_[l]);
    low_.stale = false;
    std::fill(low_.input_grad_current.begin(), low_.input_grad_current.end(), false);
  }

  // The weights in bf16 at params_'s offsets, and packed as the forward's W and the input
  // gradient's W^T (every layer but a one-output top); copies get a lock of their own.
  struct LowPrecisionWeights {
    std::vector<uint16_t> values;
    std::vector<PackedOperand> forward, input_grad;
    std::vector<bool> input_grad_current;  // per layer: input_grad[l] holds the current weights
    bool stale = true;
    std::mutex lock;
    LowPrecisionWeights() = default;
    LowPrecisionWeights(const LowPrecisionWeights& o)
        : values(o.values), forward(o.forward), input_grad(o.input_grad), input_grad_current(o.input_grad.size(), false) {}
    LowPrecisionWeights& operator=(const LowPrecisionWeights& o) {
      values = o.values;
      forward = o.forward;
      input_grad = o.input_grad;
      input_grad_current.assign(input_grad.size(), false);
      stale = true;
      return *this;
    }
  };

  Activation activation_of(int l) const { return l + 1 == layers() ? output_ : hidden_; }

  void activate(int l, Matrix<S>& y) const {
    switch (activation_of(l)) {
      case Activation::kRelu: y = y.cwiseMax(S(0)); break;
      case Activation::kTanh: y = y.array().tanh(); break;
      case Activation::kNone: break;
    }
  }
  // delta *= activation'(.), from the activation's output y.
  void derivative(int l, const Matrix<S>& y, Matrix<S>& delta) const {
    switch (activation_of(l)) {
      case Activation::kRelu: delta = (y.array() > S(0)).select(delta, S(0)); break;  // a blend, which vectorises
      case Activation::kTanh: delta.array() *= S(1) - y.array().square(); break;
      case Activation::kNone: break;
    }
  }
  void check_batch(const MatrixRef<S>& x, const Workspace& ws) const {
    if (x.rows() != inputs() || x.cols() != ws.batch)
      throw Error("MLP input is " + std::to_string(x.rows()) + " x " + std::to_string(x.cols()) +
                                  ", expected " + std::to_string(inputs()) + " x " + std::to_string(ws.batch));
  }

  static constexpr int kBlockFloats = 65536;  // a block of dX's columns: 256 KiB of fp32
  static constexpr int kKernelsWidest = 128;   // the widest layer a network on our kernels has

  std::vector<int> sizes_;
  Activation output_, hidden_;
  std::vector<size_t> weight_offset_, bias_offset_;
  Vector<S> params_, grads_;
  bool bf16_;
  bool one_output_;  // bf16 with one output (every critic): the top forward transposed, its input gradient fused below
  bool kernels_;     // bf16 through our kernels (nn/bf16_kernels.h)
  mutable LowPrecisionWeights low_;
};

}  // namespace poce::nn

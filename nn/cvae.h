#pragma once
// The conditional VAE behaviour model of POCE (as OSRL's): an encoder q(z | s, a) and a
// decoder p(a | s, z) with a tanh output; loss = MSE(reconstruction, a) + kl_weight * KL.
#include "nn/mlp.h"

namespace poce::nn {

template <typename S>
class Cvae {
 public:
  static constexpr double kLogStdMin = -4, kLogStdMax = 15;

  struct Workspace {
    typename Mlp<S>::Workspace encoder, decoder;
    Matrix<S> encoder_input, decoder_input, eps, z_std, d_reconstruction, d_encoder;
    Eigen::Array<bool, Eigen::Dynamic, Eigen::Dynamic> clamped;
  };

  Cvae(int state_dim, int action_dim, int latent_dim, const std::vector<int>& hidden)
      : state_dim_(state_dim), action_dim_(action_dim), latent_dim_(latent_dim),
        encoder_(sizes(state_dim + action_dim, hidden, 2 * latent_dim), Activation::kNone),
        decoder_(sizes(state_dim + latent_dim, hidden, action_dim), Activation::kTanh) {}

  Mlp<S>& encoder() { return encoder_; }
  const Mlp<S>& encoder() const { return encoder_; }
  Mlp<S>& decoder() { return decoder_; }
  const Mlp<S>& decoder() const { return decoder_; }
  int latent_dim() const { return latent_dim_; }

  Workspace workspace(int batch) const {
    Workspace ws{encoder_.workspace(batch), decoder_.workspace(batch), {}, {}, {}, {}, {}, {}, {}};
    ws.encoder_input.resize(state_dim_ + action_dim_, batch);
    ws.decoder_input.resize(state_dim_ + latent_dim_, batch);
    ws.eps.resize(latent_dim_, batch);
    ws.z_std.resize(latent_dim_, batch);
    ws.d_reconstruction.resize(action_dim_, batch);
    ws.d_encoder.resize(2 * latent_dim_, batch);
    ws.clamped.resize(latent_dim_, batch);
    return ws;
  }

  // With the noise in ws.eps (filled by the caller), returns the loss and adds the gradients
  // of both networks. `reconstruction` and `kl` report the two terms.
  S loss_and_backward(const MatrixRef<S>& state, const MatrixRef<S>& action, Workspace& ws, S kl_weight,
                      S* reconstruction = nullptr, S* kl = nullptr) {
    const Eigen::Index batch = state.cols();
    ws.encoder_input.topRows(state_dim_) = state;
    ws.encoder_input.bottomRows(action_dim_) = action;
    const Matrix<S>& e = encoder_.forward(ws.encoder_input, ws.encoder);
    auto mean = e.topRows(latent_dim_);
    auto raw_log_std = e.bottomRows(latent_dim_);
    ws.clamped = (raw_log_std.array() < S(kLogStdMin)) || (raw_log_std.array() > S(kLogStdMax));
    ws.z_std = raw_log_std.cwiseMax(S(kLogStdMin)).cwiseMin(S(kLogStdMax)).array().exp();
    ws.decoder_input.topRows(state_dim_) = state;
    ws.decoder_input.bottomRows(latent_dim_) = mean + ws.z_std.cwiseProduct(ws.eps);
    const Matrix<S>& recon = decoder_.forward(ws.decoder_input, ws.decoder);
    const S n_recon = static_cast<S>(action_dim_ * batch), n_latent = static_cast<S>(latent_dim_ * batch);
    const S recon_loss = (recon - action).squaredNorm() / n_recon;
    // KL(N(mean, std) || N(0, 1)), averaged over latent elements.
    const S kl_loss = (-S(0.5) * (S(1) + S(2) * ws.z_std.array().log() - mean.array().square() - ws.z_std.array().square())).sum() / n_latent;
    ws.d_reconstruction = (recon - action) * (S(2) / n_recon);
    decoder_.backward(ws.decoder_input, ws.d_reconstruction, ws.decoder, true);
    auto dz = ws.decoder.input_grad.bottomRows(latent_dim_);
    ws.d_encoder.topRows(latent_dim_) = dz + mean * (kl_weight / n_latent);
    ws.d_encoder.bottomRows(latent_dim_) =
        (dz.array() * ws.z_std.array() * ws.eps.array() + (ws.z_std.array().square() - S(1)) * (kl_weight / n_latent)) *
        (!ws.clamped).template cast<S>();
    encoder_.backward(ws.encoder_input, ws.d_encoder, ws.encoder);
    if (reconstruction) *reconstruction = recon_loss;
    if (kl) *kl = kl_loss;
    return recon_loss + kl_weight * kl_loss;
  }

  // KL(q(z | s, a) || N(0, I)) of each column of (state, action), into `kl` (1 x batch);
  // no gradients (CPQ uses it to tell out-of-distribution actions).
  void kl_per_sample(const MatrixRef<S>& state, const MatrixRef<S>& action, Workspace& ws, Matrix<S>& kl) const {
    ws.encoder_input.topRows(state_dim_) = state;
    ws.encoder_input.bottomRows(action_dim_) = action;
    const Matrix<S>& e = encoder_.forward(ws.encoder_input, ws.encoder);
    ws.z_std = e.bottomRows(latent_dim_).cwiseMax(S(kLogStdMin)).cwiseMin(S(kLogStdMax));  // log-std here
    kl = (-S(0.5) * (S(1) + S(2) * ws.z_std.array() - e.topRows(latent_dim_).array().square() - (S(2) * ws.z_std.array()).exp()))
             .colwise()
             .sum();
  }

  // Actions decoded for `state` from latent samples `z` (the caller clamps prior samples
  // to [-0.5, 0.5]); `decoder_input` is the caller's (state_dim + latent) x batch buffer.
  const Matrix<S>& decode(const MatrixRef<S>& state, const MatrixRef<S>& z, Matrix<S>& decoder_input,
                          typename Mlp<S>::Workspace& ws) const {
    decoder_input.topRows(state_dim_) = state;
    decoder_input.bottomRows(latent_dim_) = z;
    return decoder_.forward(decoder_input, ws);
  }

 private:
  static std::vector<int> sizes(int in, std::vector<int> hidden, int out) {
    hidden.insert(hidden.begin(), in);
    hidden.push_back(out);
    return hidden;
  }

  int state_dim_, action_dim_, latent_dim_;
  Mlp<S> encoder_, decoder_;
};

}  // namespace poce::nn

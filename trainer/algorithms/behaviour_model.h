#pragma once
// The behaviour model POCE, BCQ-Lag and CPQ-Lag share: a CVAE of the data's actions given
// (s, M) (Eq. 12), one Adam per half, its batch workspace, one ELBO step, and the names its
// tensors have in checkpoints.
#include <vector>

#include "shared/rng.h"
#include "trainer/algorithms/batch.h"
#include "nn/cvae.h"
#include "nn/noise.h"
#include "nn/optim.h"

namespace poce::trainer {

struct BehaviourModel {
  BehaviourModel(int state_dim, int action_dim, const std::vector<int>& hidden, double lr, int batch)
      : cvae(state_dim, action_dim, 2 * action_dim, hidden),
        encoder_adam(lr, cvae.encoder().params().size()),
        decoder_adam(lr, cvae.decoder().params().size()),
        ws(cvae.workspace(batch)) {}

  void init(Rng& rng) {
    cvae.encoder().init(rng);
    cvae.decoder().init(rng);
  }

  struct Loss {
    float total = 0, reconstruction = 0, kl = 0;
  };
  // One step on the batch's (s, a): noise from `rng`, the ELBO's gradient, both Adams.
  Loss update(const Batch& b, float kl_weight, Rng& rng) {
    draw_noise(rng);
    return step(b, kl_weight);
  }
  // update() in two parts, so that the step can run beside other work once the draws are made.
  void draw_noise(Rng& rng) { nn::fill_normal(rng, ws.eps); }
  Loss step(const Batch& b, float kl_weight) {
    cvae.encoder().zero_grad();
    cvae.decoder().zero_grad();
    Loss loss;
    loss.total = cvae.loss_and_backward(b.state, b.action, ws, kl_weight, &loss.reconstruction, &loss.kl);
    encoder_adam.update(cvae.encoder().params(), cvae.encoder().grads());
    decoder_adam.update(cvae.decoder().params(), cvae.decoder().grads());
    return loss;
  }

  // Calls f(name, params, adam) for both halves, as checkpoints name them.
  template <typename Self, typename F>
  static void visit(Self& self, F&& f) {
    f("cvae.encoder", self.cvae.encoder().params(), &self.encoder_adam);
    f("cvae.decoder", self.cvae.decoder().params(), &self.decoder_adam);
  }

  nn::Cvae<float> cvae;
  nn::Adam<float> encoder_adam, decoder_adam;
  nn::Cvae<float>::Workspace ws;
};

}  // namespace poce::trainer

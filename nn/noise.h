#pragma once
// The noise every algorithm draws: standard normals for reparameterised samples, and the
// CVAE's prior samples clamped to [-0.5, 0.5] (as BCQ decodes).
#include <algorithm>

#include "shared/rng.h"
#include "nn/mlp.h"

namespace poce::nn {

inline void fill_normal(Rng& rng, Matrix<float>& m) {
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.normal());
}

inline void fill_clamped_latent(Rng& rng, Matrix<float>& z) {
  for (Eigen::Index i = 0; i < z.size(); ++i) z.data()[i] = std::clamp(static_cast<float>(rng.normal()), -0.5f, 0.5f);
}

}  // namespace poce::nn

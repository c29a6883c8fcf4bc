#pragma once
// The face of an algorithm whose constraint check rolls its policy in a model learnt from the
// data (POCE's --check model): offline RL still, but it needs the raw data and a way from raw
// states to the networks' inputs, which the run gives it once before the first update.
#include <functional>
#include <string>

#include "shared/shard.h"
#include "trainer/algorithms/actor.h"
#include "nn/mlp.h"

namespace poce::trainer {

struct ModelAccess {
  Actor& policy;                 // the algorithm's own actor, on raw (s, M)
  const TransitionArrays& raw;   // the data as collected (every observation dimension, rewards unscaled); outlives the run
  std::string data_path;
  std::function<void(const nn::Matrix<float>& raw_state, nn::Matrix<float>& net_state)> encode;
  int threads = 1;
};

class ModelTraining {
 public:
  virtual ~ModelTraining() = default;
  virtual bool uses_model() const = 0;
  virtual void connect_model(const ModelAccess& access) = 0;
};

// `algorithm`'s model face where this configuration uses a learnt model, else nullptr.
template <typename Algorithm>
ModelTraining* model_training(Algorithm& algorithm) {
  auto* training = dynamic_cast<ModelTraining*>(&algorithm);
  return training && training->uses_model() ? training : nullptr;
}

}  // namespace poce::trainer

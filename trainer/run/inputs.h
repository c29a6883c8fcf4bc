#pragma once
// What the networks see of an augmented state (s, M): the observation dimensions the run
// keeps, each standardised by the training data's mean and std and clipped, then M as it
// is (it already lies in [0, 1] and its scale carries the state-wise budget). The same
// transform runs on training batches, in evaluation and in `evaluate`, from the checkpoint.
#include <cmath>
#include <string>
#include <vector>

#include "shared/shard.h"
#include "nn/checkpoint.h"
#include "trainer/run/evaluate.h"

namespace poce::trainer {

struct InputTransform {
  static constexpr float kStdFloor = 1e-2f;  // near-constant inputs are centred, not blown up
  static constexpr float kClip = 10.0f;      // normalised values beyond +-10 std are clipped

  int obs_dim = 0, num_costs = 0;  // the raw observation and M
  std::vector<int> kept;           // raw observation dimensions the networks see, ascending
  std::vector<float> mean, scale;  // per kept dimension: (x - mean) * scale
  float clip = INFINITY;           // kClip when normalising; raw values pass unclipped

  int kept_obs_dim() const { return static_cast<int>(kept.size()); }
  // One raw observation (obs_dim values) into the kept, normalised values (kept_obs_dim()).
  void apply(const float* raw_obs, float* out) const;

  void save(nn::Checkpoint& checkpoint) const;
  // Throws naming `path` when the checkpoint holds no transform or a malformed one.
  static InputTransform load(const nn::Checkpoint& checkpoint, const std::string& path);
};

// The observation dimensions an `--obs-exclude` list removes: an entry removes every name
// equal to it or starting with it and "_" ("gyro" removes gyro_x, gyro_y, gyro_z). Throws
// naming the entry when it matches nothing.
std::vector<int> kept_dimensions(const std::vector<std::string>& obs_names, const std::vector<std::string>& exclude);

// The motion sensors a task's scripted behaviour never reads, through which a cloned policy
// copies its own previous action (README: "What the networks see"); none for other tasks.
std::vector<std::string> default_obs_exclude(const std::string& task);

// Mean and std of the kept dimensions over `data`'s observations (identity when !normalise).
InputTransform fit_input_transform(const TransitionArrays& data, std::vector<int> kept, bool normalise);

// Rewrites obs and next_obs of `data` in place to the transform's kept, normalised values.
void transform_observations(const InputTransform& transform, TransitionArrays& data);

// An actor on raw (s, M) that transforms its input for an actor trained on transformed ones.
class TransformedActor final : public Actor {
 public:
  TransformedActor(InputTransform transform, Actor& inner) : transform_(std::move(transform)), inner_(inner) {}
  int state_dim() const override { return transform_.obs_dim + transform_.num_costs; }
  int action_dim() const override { return inner_.action_dim(); }
  void act(const nn::MatrixRef<float>& state, nn::Matrix<float>& action) override;
  bool sample_actions(uint64_t seed) override { return inner_.sample_actions(seed); }

 private:
  InputTransform transform_;
  Actor& inner_;
  nn::Matrix<float> input_;
};

}  // namespace poce::trainer

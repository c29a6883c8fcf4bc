#pragma once
// The face of an algorithm whose training plays episodes in the simulator (POCE's --check
// online): not offline RL, so the run connects it explicitly and records its use. The
// episodes come through EpisodePlayer, which the run implements: algorithms/ never links
// the simulator.
#include <cstdint>
#include <optional>
#include <vector>

#include "shared/shard.h"
#include "trainer/algorithms/algorithm.h"

namespace poce::trainer {

// One episode of the algorithm's policy: its return and, per cost, its cost sum and largest
// single-step cost.
struct CheckEpisode {
  float reward = 0;
  std::vector<float> cost, max_step_cost;
  uint32_t length = 0;
};

// Plays the algorithm's own policy (its actor, through the run's input transform) in the
// task's simulator, on layouts none of the data's episodes used.
class EpisodePlayer {
 public:
  virtual ~EpisodePlayer() = default;
  // Episode `episode` of the run's check stream, cut at `steps` steps.
  virtual CheckEpisode play(uint64_t episode, uint32_t steps) = 0;
};

// What the run gives such an algorithm once, before the first update.
struct SimulatorAccess {
  EpisodePlayer& episodes;       // outlives the training
  const TransitionArrays& data;  // the training data, rewards times reward_scale
  double reward_scale;
};
// How much of the simulator such training used so far, and what its check window reads.
struct SimulatorUse {
  int64_t episodes = 0, steps = 0;
  double window_reward = 0;
  std::vector<double> window_cost;  // per cost
  bool window_holds = false;  // a full window within every limit: best.ckpt's rule for such runs
  double seconds = 0;         // wall time its episodes took in this process (not checkpointed)
};

class SimulatorTraining {
 public:
  virtual ~SimulatorTraining() = default;
  // Whether this configuration plays episodes at all (false: an offline run after all).
  virtual bool uses_simulator() const = 0;
  // Called once, before the first update.
  virtual void connect_simulator(const SimulatorAccess& access) = 0;
  virtual SimulatorUse simulator_use() const = 0;
};

// `algorithm`'s simulator face where this configuration uses the simulator, else nullptr.
inline SimulatorTraining* simulator_training(Algorithm& algorithm) {
  auto* training = dynamic_cast<SimulatorTraining*>(&algorithm);
  return training && training->uses_simulator() ? training : nullptr;
}
inline std::optional<SimulatorUse> simulator_use_of(const Algorithm& algorithm) {
  const auto* training = dynamic_cast<const SimulatorTraining*>(&algorithm);
  return training && training->uses_simulator() ? std::optional(training->simulator_use()) : std::nullopt;
}

}  // namespace poce::trainer

#pragma once
// What every offline algorithm offers the training loop: an update on a batch, the policy
// to evaluate, and its state for checkpoints.
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "shared/rng.h"
#include "trainer/batch.h"
#include "trainer/evaluate.h"
#include "trainer/nn/checkpoint.h"
#include "trainer/nn/optim.h"

namespace poce::trainer {

// One update's diagnostics: every loss, mean Q values, the branch taken.
using StepStats = std::map<std::string, double>;
// Per state of a batch (1 x B each): every critic at the batch's own (s, a), the min of its
// twin, named as run.cc's Monte-Carlo returns ("reward", "cumulative_K", "increment_K").
using CriticRows = std::map<std::string, Matrix<float>>;

// What the run gives an algorithm whose training plays episodes in the simulator (POCE's
// --check online), once, before the first update. Such training is not offline RL.
struct SimulatorAccess {
  Actor& policy;                 // the algorithm's own actor, on raw (s, M)
  const EvalConfig& eval;        // the task, D_bar and the data's layouts
  const TransitionArrays& data;  // the training data, rewards times reward_scale
  double reward_scale;
  uint64_t seed;
};
// How much of the simulator such training used so far, and what its check window reads.
struct SimulatorUse {
  int64_t episodes = 0, steps = 0;
  double window_reward = 0;
  std::vector<double> window_cost;  // per cost
  bool window_holds = false;  // a full window within every limit: best.ckpt's rule for such runs
  double seconds = 0;         // wall time its episodes took in this process (not checkpointed)
};

class Algorithm {
 public:
  virtual ~Algorithm() = default;
  virtual std::string name() const = 0;
  virtual StepStats update(const Batch& batch) = 0;
  virtual Actor& actor() = 0;
  // The critics on the batch's own (s, a); none for critic-free methods.
  virtual CriticRows critic_rows(const Batch& /*batch*/) { return {}; }
  // Their means: what the diagnostics set against the Monte-Carlo returns.
  StepStats critic_values(const Batch& batch) {
    StepStats means;
    for (const auto& [name, rows] : critic_rows(batch)) means[name] = rows.mean();
    return means;
  }
  // Where a constraint check picks the actor's objective per state: the objective of each
  // state of `rows` (critic_rows of a batch) by the check's rule, 0 the reward, 1 + j cost
  // critic j (cumulative 0, increment 0, cumulative 1, ...); empty for the other methods.
  virtual std::vector<int> check_branches(const CriticRows& /*rows*/) const { return {}; }
  // What the run's end should warn of (a check that never or always fired), or nothing.
  virtual std::string end_of_run_warning() const { return {}; }
  // Where training uses the simulator: the run connects it once, and reads its use.
  virtual void connect_simulator(const SimulatorAccess& /*access*/) {}
  virtual std::optional<SimulatorUse> simulator_use() const { return std::nullopt; }
  // Every tensor of its state (parameters, targets, optimiser moments, multipliers) under its
  // checkpoint name, and its random generator: what save and load write and read.
  using StateVisitor = std::function<void(const std::string& name, nn::Vector<float>& values, nn::Adam<float>* adam)>;
  virtual void visit_state(const StateVisitor& visit) = 0;
  virtual Rng& rng() = 0;
  void save(nn::Checkpoint& checkpoint) const;
  void load(const nn::Checkpoint& checkpoint);
};

// Writing only reads the state, so the visitor runs on a non-const view of this.
inline void Algorithm::save(nn::Checkpoint& checkpoint) const {
  auto& self = const_cast<Algorithm&>(*this);
  self.visit_state(nn::checkpoint_writer(checkpoint));
  nn::put_rng(checkpoint, self.rng());
}
inline void Algorithm::load(const nn::Checkpoint& checkpoint) {
  visit_state(nn::checkpoint_reader(checkpoint));
  nn::get_rng(checkpoint, rng());
}

}  // namespace poce::trainer

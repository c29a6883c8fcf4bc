#pragma once
// What every offline algorithm offers the training loop: an update on a batch, the policy
// to evaluate, and its state for checkpoints. Optional faces (a constraint check's branches,
// training that uses the simulator) are interfaces of their own that the run looks for.
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "shared/rng.h"
#include "trainer/algorithms/actor.h"
#include "trainer/algorithms/batch.h"
#include "nn/checkpoint.h"
#include "nn/optim.h"

namespace poce::trainer {

// One update's diagnostics: every loss, mean Q values, the branch taken.
using StepStats = std::map<std::string, double>;
// Per state of a batch (1 x B each): every critic at the batch's own (s, a), the min of its
// twin, named as run.cc's Monte-Carlo returns ("reward", "cumulative_K", "increment_K").
using CriticRows = std::map<std::string, Matrix<float>>;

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
  // Every tensor of its state (parameters, targets, optimiser moments, multipliers) under its
  // checkpoint name, and its random generator: what save and load write and read.
  using StateVisitor = std::function<void(const std::string& name, nn::Vector<float>& values, nn::Adam<float>* adam)>;
  virtual void visit_state(const StateVisitor& visit) = 0;
  virtual Rng& rng() = 0;
  // The factor on the limits its checks read (POCE's --check-limit-scale): the run resolves
  // the run's ConstraintLimits with it, for the best-checkpoint rule and run.json too.
  virtual double check_limit_scale() const { return 1.0; }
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

#pragma once
// What every offline algorithm offers the training loop: an update on a batch, the policy
// to evaluate, and its state for checkpoints.
#include <functional>
#include <map>
#include <string>

#include "shared/rng.h"
#include "trainer/batch.h"
#include "trainer/evaluate.h"
#include "trainer/nn/checkpoint.h"
#include "trainer/nn/optim.h"

namespace poce::trainer {

// One update's diagnostics: every loss, mean Q values, the branch taken.
using StepStats = std::map<std::string, double>;

class Algorithm {
 public:
  virtual ~Algorithm() = default;
  virtual std::string name() const = 0;
  virtual StepStats update(const Batch& batch) = 0;
  virtual Actor& actor() = 0;
  // Mean critic values on the batch's own (s, a), named as the Monte-Carlo returns of
  // run.cc's diagnostics ("reward", "cumulative_K", "increment_K"); none for critic-free methods.
  virtual StepStats critic_values(const Batch& /*batch*/) { return {}; }
  // What the run's end should warn of (a check that never or always fired), or nothing.
  virtual std::string end_of_run_warning() const { return {}; }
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

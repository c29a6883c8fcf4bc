#pragma once
// What every offline algorithm offers the training loop: an update on a batch, the policy
// to evaluate, and its state for checkpoints.
#include <map>
#include <string>

#include "trainer/batch.h"
#include "trainer/evaluate.h"
#include "trainer/nn/checkpoint.h"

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
  virtual void save(nn::Checkpoint& checkpoint) const = 0;
  virtual void load(const nn::Checkpoint& checkpoint) = 0;
};

}  // namespace poce::trainer

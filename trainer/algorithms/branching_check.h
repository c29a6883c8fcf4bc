#pragma once
// The face of an algorithm whose constraint check picks the actor's objective per state (POCE),
// which the run looks for (dynamic_cast) to trace the branches and warn at the end.
#include <string>
#include <vector>

#include "trainer/algorithms/algorithm.h"

namespace poce::trainer {

class BranchingCheck {
 public:
  virtual ~BranchingCheck() = default;
  // The objective of each state of `rows` (critic_rows of a batch) by the check's rule: 0 the
  // reward, 1 + j cost critic j (cumulative 0, increment 0, cumulative 1, ...).
  virtual std::vector<int> check_branches(const CriticRows& rows) const = 0;
  // What the run's end should warn of (a check that never or always fired), or nothing.
  virtual std::string end_of_run_warning() const = 0;
};

}  // namespace poce::trainer

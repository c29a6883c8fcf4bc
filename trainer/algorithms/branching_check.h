#pragma once
// The face of an algorithm whose constraint check picks the actor's objective per state (POCE),
// which the run looks for (dynamic_cast) to trace the branches and remark on them at the end.
#include <optional>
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
  // What the run's end should say of the check, or nothing: a check that always sent the actor
  // to a cost critic, or one that never did while the final evaluation's worst mean episode
  // cost (`evaluated_cost`, none without an evaluation) is over c_bar.
  virtual std::string end_of_run_note(std::optional<double> evaluated_cost) const = 0;
};

}  // namespace poce::trainer

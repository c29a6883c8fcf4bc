#include "trainer/algorithms/poce/levers.h"

#include "trainer/algorithms/settings_flags.h"

namespace poce::trainer {

void add_poce_lever_flags(CLI::App& app, PoceLevers& p) {
  const std::string group = "POCE's levers";
  add_setting(app, "--alpha-lr", p.alpha_lr, "Learn the entropy weight at this rate to hold the entropy at its target (0: fixed)")
      ->check(CLI::NonNegativeNumber)->group(group);
  add_setting(app, "--target-entropy-per-dim", p.target_entropy_per_dim, "Target entropy per action dimension for a learnt alpha (SAC: -1)")
      ->group(group);
  add_switch(app, "--entropy-in-target,!--no-entropy-in-target", p.entropy_in_target,
             "-alpha log pi(a'|s') in the reward critic's target (SAC, public code); --no-entropy-in-target: Eq. 9's plain target, "
             "the entropy only in the actor's loss")->group(group);
  add_choice(app, "--cost-twin", p.cost_twin, {{"min", CostTwin::kMin}, {"mean", CostTwin::kMean}, {"max", CostTwin::kMax}},
             "Cost critics' targets from the twin's min (public code), mean, or max (never underestimating)")->group(group);
  add_choice(app, "--cost-next-action", p.cost_next_action,
             {{"sample", CostNextAction::kSample}, {"max", CostNextAction::kMax}, {"max-cumulative", CostNextAction::kMaxCumulative}},
             "Cost critics' Bellman targets at s': sample (one a' ~ pi, public code), max (over --samples policy actions, Eq. 10), "
             "max-cumulative (the max for Q^c only)")->group(group);
  add_switch(app, "--clip-cost-targets,!--no-clip-cost-targets", p.clip_cost_targets,
             "Clip the cost critics' next values (Bellman and pseudo targets) to their true range: Q^c to [0, 1/(1 - gamma)], "
             "Q^D to [0, 1 - M]")->group(group);
  add_setting(app, "--cost-branch-cloning", p.cost_branch_cloning,
              "--actor primal: add this times -log pi(a_data | s) on the states the check sends to a cost critic, whose "
              "minimiser can be a stop inside a hazard, where no data transition stays")
      ->check(CLI::NonNegativeNumber)->group(group);
  add_switch(app, "--cost-branch-cloning-safe,!--no-cost-branch-cloning-safe", p.cost_branch_cloning_safe,
             "--cost-branch-cloning only of the data's actions whose own Monte-Carlo cost-to-go (every cost critic's) is "
             "within the check's limits: the data's safe continuations, not the whole behaviour mix")->group(group);
  add_switch(app, "--crr-normalize-advantage,!--no-crr-normalize-advantage", p.crr_normalize_advantage,
             "--actor crr: divide the advantages by their batch standard deviation before the temperature (AWAC practice)")->group(group);
}

void combine_twin(CostTwin rule, const Matrix<float>& a, const Matrix<float>& b, Matrix<float>& out) {
  switch (rule) {
    case CostTwin::kMin: out = a.cwiseMin(b); return;
    case CostTwin::kMean: out = 0.5f * (a + b); return;
    case CostTwin::kMax: out = a.cwiseMax(b); return;
  }
}

void clip_cost_values(StridedRef values, const ConstStridedRef& max_cost, double gamma, bool increment) {
  if (!increment) {
    values = values.cwiseMax(0.0f).cwiseMin(static_cast<float>(1.0 / (1.0 - gamma)));
    return;
  }
  values = values.cwiseMax(0.0f).cwiseMin((1.0f - max_cost.array()).matrix());
}

}  // namespace poce::trainer

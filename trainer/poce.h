#pragma once
// POCE (Primal policy Optimization with Conservative Estimation), Algorithm 1 of the paper:
// CVAE behaviour model (Eq. 12), reward critic by CQL (Eq. 9), cumulative and increment cost
// critics by the conditional Bellman loss with CVAE pseudo targets (Eq. 11), the offline
// constraint check on the batch and the primal switch (Eq. 8), Polyak targets.
#include <memory>
#include <string>
#include <vector>

#include "trainer/algorithm.h"
#include "trainer/behaviour_model.h"
#include "trainer/critic_set.h"
#include "trainer/multiplier.h"
#include "trainer/nn/cvae.h"
#include "trainer/nn/optim.h"
#include "trainer/nn/twin_critic.h"
#include "trainer/online_check.h"
#include "shared/workers.h"
#include "trainer/registry.h"
#include "trainer/training_config.h"

namespace poce::trainer {

// POCE's own settings beside the shared ones (its defaults: the public code's).
struct PoceOptions {
  double alpha = 0.2;             // entropy weight (SAC-style targets and actor): fixed, or its start
  double alpha_lr = 0.0;          // > 0: alpha learnt (SAC) to hold the entropy at its target
  double target_entropy_per_dim = -1.0;  // the target: this times the action dimension (SAC: -|A|)
  bool entropy_in_target = true;  // -alpha log pi(a'|s') in the reward critic's target (SAC, the
                                  // public code); false: Eq. 9's plain Bellman target
  std::string actor = "primal";    // primal: Eq. 8, the branch's critic at pi's actions; crr: the
                                  // public code's advantage-weighted cloning of the data's actions
  double crr_beta = 1.0;          // temperature of --actor crr's weights exp(A / beta)
  double cql_weight = 1.0;        // kappa of Eq. 9 (min_q_weight)
  double cql_target_gap = 0.0;    // > 0: CQL's Lagrange form, kappa times a multiplier learnt to
                                  // hold the penalty at this gap; 0: the fixed weight kappa
  double cql_multiplier_lr = 1e-3;
  bool calql = false;             // Cal-QL: the pushed-down policy values bounded below by the data
                                  // state's Monte-Carlo return (Nakamoto et al. 2023)
  int mc_pretrain_steps = 0;      // the first this many updates fit every critic to the data's
                                  // Monte-Carlo returns (no actor update), then TD
  double cost_lambda = 0.995;     // lambda of Eq. 11: weight of the in-distribution term
  std::string check_aggregation = "max";  // max (paper), mean, quantile
  double check_quantile = 0.9;
  double crpo_tolerance = 0.0;    // eta: a constraint counts as violated above limit + eta
  double check_limit_scale = 1.0;  // the check's limits times this: < 1 allows for cost critics
                                   // that underrate the policy's own cost
  double cost_branch_cloning = 0;  // --actor primal: this times -log pi(a_data | s) on the cost
                                   // branch's states, so that its actions stay the data's kind
  bool cost_branch_cloning_safe = false;  // clone only the data actions whose Monte-Carlo cost-to-go
                                          // is within the check's limits
  std::string primal_switch = "batch";  // batch: one branch per update from the aggregated check
                                  // (paper); state: each state follows the branch its own values pick
  bool reward_conservatism = true;  // false: POCE-Qr (no CQL penalty)
  bool cost_conservatism = true;    // false: POCE-Qx (plain Bellman for the cost critics)
  bool pseudo_target_max = true;    // max over CVAE actions (paper, MCQ); false: their mean
  std::string cost_twin = "min";    // cost critics' targets from the twin's min (public code,
                                    // MCQ), mean, or max (never underestimating)
  std::string cost_next_action = "sample";  // the cost critics' Bellman targets at s': one a' ~ pi
                                    // (public code), max over --samples policy actions (Eq. 10), or
                                    // max-cumulative (the max for Q^c, one a' for the undiscounted Q^D)
  int cost_next_samples = 0;        // the max over the first this many of them (0: all --samples)
  bool next_max(bool increment) const { return cost_next_action == "max" || (cost_next_action == "max-cumulative" && !increment); }
  bool clip_cost_targets = true;    // next values in their true range: Q^c in [0, 1/(1 - gamma)],
                                    // Q^D in [0, 1 - M] (M can only rise to 1)
  int target_update_every = 0;      // > 0: every critic's target copied every this many updates
                                    // (hard updates) instead of Polyak averaging at --tau
  bool cost_mc_floor = false;       // cost critics' Bellman targets at least the data's own
                                    // Monte-Carlo cost-to-go (a policy no safer than the data's)
  std::string check = "offline";    // offline: the cost critics on the data's states (paper); online:
                                    // the public code's episodes in the simulator (not offline RL)
  OnlineCheckOptions online;
  double crr_cost_beta = 0;         // --actor crr: the cost branch's temperature (0: crr_beta)
  bool crr_normalize_advantage = false;  // --actor crr: advantages over their batch std first (AWAC practice)
};

struct PoceConfig : TrainingConfig, PoceOptions {
  PoceConfig() = default;
  PoceConfig(const TrainingConfig& shared, const PoceOptions& own) : TrainingConfig(shared), PoceOptions(own) {}
};

// POCE's own flags (the check, the conservatism, entropy); the shared ones are in settings.cc.
void add_poce_flags(CLI::App& app, PoceOptions& config);
AlgorithmEntry poce_algorithm();

// Any block of a matrix, rows included, without a copy.
using StridedRef = Eigen::Ref<Matrix<float>, 0, Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>>;
using ConstStridedRef = Eigen::Ref<const Matrix<float>, 0, Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>>;

// Cost values (1 x B) into their true range: a discounted cost sum in [0, 1/(1 - gamma)],
// the increments still to come in [0, 1 - M] for the states' max costs `max_cost` (1 x B).
void clip_cost_values(StridedRef values, const ConstStridedRef& max_cost, double gamma, bool increment);

class Poce final : public Algorithm {
 public:
  Poce(const PoceConfig& config, int obs_dim, int action_dim, int num_costs, uint64_t seed);
  ~Poce() override;
  std::string name() const override { return "poce"; }
  StepStats update(const Batch& batch) override;
  Actor& actor() override { return eval_actor_; }
  void visit_state(const StateVisitor& visit) override;
  Rng& rng() override { return rng_; }
  CriticRows critic_rows(const Batch& batch) override;
  // The per-state rule of choose_state_branches on the cost critics of `rows`, at the rows'
  // own actions (training checks sampled ones), under this run's limits.
  std::vector<int> check_branches(const CriticRows& rows) const override;
  std::string end_of_run_warning() const override;
  void connect_simulator(const SimulatorAccess& access) override;
  std::optional<SimulatorUse> simulator_use() const override;

  // The constraint check (line 6-10): the branch for aggregated critic values of each cost.
  static Branch choose_branch(const std::vector<double>& cumulative, const std::vector<double>& increment,
                              double cumulative_limit, double increment_limit, double tolerance, int* cost_index);
  // The same rule per state: column j of `one_hot` ((1 + 2 costs) x B) marks row 0 (reward) or
  // 1 + the violated cost critic (2k cumulative, 2k + 1 increment of cost k) of state j.
  static void choose_state_branches(const std::vector<Matrix<float>>& cost_values, double cumulative_limit,
                                    double increment_limit, double tolerance, Matrix<float>& one_hot);
  // Aggregates per-state values by the configured rule (max, mean or quantile).
  double aggregate(const Matrix<float>& values) const;

  // For tests: the networks.
  nn::TwinCritic<float>& reward_critic() { return critics_.reward(); }
  nn::TwinCritic<float>& cumulative_critic(int k) { return critics_.cumulative(k); }
  nn::TwinCritic<float>& increment_critic(int k) { return critics_.increment(k); }
  nn::Cvae<float>& cvae() { return behaviour_.cvae; }
  nn::TanhGaussianPolicy<float>& policy() { return actor_; }

  struct Scratch;  // every buffer of a step (poce.cc)

 private:
  void update_cvae(const Batch& b, StepStats& stats);
  void prepare_samples(const Batch& b);
  void update_reward_critic(const Batch& b, StepStats& stats);
  void update_cost_critics(const Batch& b, StepStats& stats);
  Branch check_constraints(const Batch& b, StepStats& stats, int* cost_index);
  void update_actor(const Batch& b, StepStats& stats);
  void update_actor_crr(const Batch& b, Branch branch, int cost_index, StepStats& stats);
  void update_targets();
  // 0 in `weight` where a data action's own Monte-Carlo cost-to-go (any cost critic's) is over
  // the check's limits: what remains are the data's safe continuations.
  void keep_safe_continuations(const Batch& b, Matrix<float>& weight) const;
  int64_t updates_done() { return critics_.adam(CriticSet::kReward, 0).step; }  // the reward critic steps every update

  PoceConfig config_;
  int obs_dim_, action_dim_, num_costs_, state_dim_;
  Rng rng_;
  nn::TanhGaussianPolicy<float> actor_;
  TanhGaussianActor eval_actor_{actor_};
  CriticSet critics_;  // reward, then per cost its cumulative and increment critics
  // The j-th cost critic (cumulative k = j / 2 for even j, its increment critic for odd j).
  nn::TwinCritic<float>& cost_critic(int j) { return *critics_.critics[CriticSet::cost_index(j)]; }
  // The check's limit on the j-th cost critic: c_bar's threshold or D_bar, times --check-limit-scale.
  double check_limit(int j) const {
    return config_.check_limit_scale * (j % 2 ? config_.statewise_limit : config_.cumulative_threshold());
  }
  BehaviourModel behaviour_;
  nn::Adam<float> actor_adam_;
  LearntMultiplier alpha_;  // the entropy weight; a constant unless alpha_lr > 0
  LearntMultiplier cql_multiplier_;  // CQL's Lagrange multiplier; 1 unless cql_target_gap > 0
  Workers workers_;
  std::unique_ptr<Scratch> scratch_;
  std::unique_ptr<CheckWindow> check_window_;       // --check online
  std::unique_ptr<CheckEpisodes> check_episodes_;  // given by connect_simulator
  std::optional<double> reward_gate_;
  double check_seconds_ = 0;  // wall time of the check episodes in this process
  bool pretraining_ = false;  // this update fits the critics to Monte-Carlo returns
  int64_t branch_counts_[3] = {0, 0, 0};  // steps (states with --switch state) per Branch in this process,
                                          // for the end-of-run warning
};

}  // namespace poce::trainer

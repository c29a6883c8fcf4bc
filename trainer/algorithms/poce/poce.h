#pragma once
// POCE (Primal policy Optimization with Conservative Estimation), Algorithm 1 of the paper:
// CVAE behaviour model (Eq. 12), reward critic by CQL (Eq. 9), cumulative and increment cost
// critics by the conditional Bellman loss with CVAE pseudo targets (Eq. 11), the offline
// constraint check on the batch and the primal switch (Eq. 8), Polyak targets.
#include <memory>
#include <string>
#include <vector>

#include "shared/workers.h"
#include "trainer/algorithms/algorithm.h"
#include "trainer/algorithms/behaviour_model.h"
#include "trainer/algorithms/branching_check.h"
#include "trainer/algorithms/critic_set.h"
#include "trainer/algorithms/entry.h"
#include "trainer/algorithms/multiplier.h"
#include "trainer/algorithms/poce/levers.h"
#include "trainer/algorithms/poce/model_check.h"
#include "trainer/algorithms/poce/offline_check.h"
#include "trainer/algorithms/poce/online_check.h"
#include "trainer/algorithms/training_config.h"
#include "nn/cvae.h"
#include "nn/optim.h"
#include "nn/twin_critic.h"
#include "trainer/algorithms/simulator_training.h"

namespace poce::trainer {

enum class PoceActor { kPrimal, kCrr };
enum class ConstraintCheck { kOffline, kOnline, kModel };

// Algorithm 1's own settings beside the shared ones (defaults: the public code's); the two
// constraint checks and the levers each bring their own.
struct PoceOptions {
  double alpha = 0.2;        // entropy weight (SAC-style targets and actor); its start under --alpha-lr
  PoceActor actor = PoceActor::kPrimal;  // primal: Eq. 8, the branch's critic at pi's actions; crr:
                                         // the public code's advantage-weighted cloning of the data's actions
  double crr_beta = 1.0;     // temperature of --actor crr's weights exp(A / beta)
  double cql_weight = 1.0;   // kappa of Eq. 9 (min_q_weight)
  double cost_lambda = 0.995;  // lambda of Eq. 11: weight of the in-distribution term
  bool reward_conservatism = true;  // false: POCE-Qr (no CQL penalty; Fig. 4)
  bool cost_conservatism = true;    // false: POCE-Qx (plain Bellman for the cost critics; Fig. 4)
  ConstraintCheck check = ConstraintCheck::kOffline;  // offline: the cost critics on the data's states
                                   // (paper); online: the public code's episodes in the simulator;
                                   // model: the policy rolled in a dynamics model learnt from the data
  OfflineCheckOptions offline;
  OnlineCheckOptions online;
  ModelCheckOptions model;
  PoceLevers levers;
};

struct PoceConfig : TrainingConfig, PoceOptions {
  PoceConfig() = default;
  PoceConfig(const TrainingConfig& shared, const PoceOptions& own) : TrainingConfig(shared), PoceOptions(own) {}
};

// POCE's flags (Algorithm 1's, then its checks' and levers'); the shared ones are in run/settings.cc.
void add_poce_flags(CLI::App& app, PoceOptions& config);
AlgorithmEntry poce_algorithm();

class Poce final : public Algorithm, public BranchingCheck, public SimulatorTraining, public ModelTraining {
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
  std::string end_of_run_note(std::optional<double> evaluated_cost) const override;
  bool uses_simulator() const override { return check_window_ != nullptr; }
  void connect_simulator(const SimulatorAccess& access) override;
  double check_limit_scale() const override { return config_.offline.limit_scale; }
  SimulatorUse simulator_use() const override;
  bool uses_model() const override { return model_check_ != nullptr; }
  void connect_model(const ModelAccess& access) override;

  // For tests: the networks.
  nn::TwinCritic<float>& reward_critic() { return critics_.reward(); }
  nn::TwinCritic<float>& cumulative_critic(int k) { return critics_.cumulative(k); }
  nn::Cvae<float>& cvae() { return behaviour_.cvae; }
  nn::TanhGaussianPolicy<float>& policy() { return actor_; }

  struct Scratch;  // every buffer of a step (poce.cc)

  // Wall seconds of each stage of update() so far in this process (the benchmark's lines).
  struct StageSeconds {
    double behaviour_model_and_samples = 0, reward_critic = 0, cost_critics = 0, check = 0, actor = 0, targets = 0;  // the CVAE step and the samples run side by side
  };
  const StageSeconds& stage_seconds() const { return stage_seconds_; }

 private:
  void update_cvae_and_samples(const Batch& b, StepStats& stats);
  void prepare_samples(const Batch& b);
  void update_reward_critic(const Batch& b, StepStats& stats);
  void update_cost_critics(const Batch& b, StepStats& stats);
  Branch check_constraints(const Batch& b, StepStats& stats, int* cost_index);
  void update_actor(const Batch& b, StepStats& stats);
  void update_actor_crr(const Batch& b, Branch branch, int cost_index, StepStats& stats);
  void update_targets();
  void run_model_check();
  // 0 in `weight` where a data action's own Monte-Carlo cost-to-go (any cost critic's) is over
  // the check's limits: what remains are the data's safe continuations.
  void keep_safe_continuations(const Batch& b, Matrix<float>& weight) const;
  int64_t updates_done() { return critics_.adam(CriticSet::kReward, 0).step; }  // the reward critic steps every update

  PoceConfig config_;
  ConstraintLimits limits_;  // config_'s, with --check-limit-scale
  int obs_dim_, action_dim_, num_costs_, state_dim_;
  Rng rng_;
  nn::TanhGaussianPolicy<float> actor_;
  TanhGaussianActor eval_actor_{actor_};
  CriticSet critics_;  // reward, then per cost its cumulative and increment critics
  // The j-th cost critic (cumulative k = j / 2 for even j, its increment critic for odd j).
  nn::TwinCritic<float>& cost_critic(int j) { return *critics_.critics[CriticSet::cost_index(j)]; }
  // The offline check's limit on the j-th cost critic (c_bar's reading or D_bar, scaled).
  double check_limit(int j) const { return j % 2 ? limits_.check_statewise() : limits_.offline_cumulative(); }
  BehaviourModel behaviour_;
  nn::Adam<float> actor_adam_;
  LearntMultiplier alpha_;  // the entropy weight; a constant unless alpha_lr > 0
  Workers workers_;
  std::unique_ptr<Scratch> scratch_;
  std::unique_ptr<CheckWindow> check_window_;       // --check online
  EpisodePlayer* check_episodes_ = nullptr;  // given by connect_simulator
  std::optional<double> reward_gate_;
  uint64_t seed_ = 0;
  std::unique_ptr<ModelCheck> model_check_;  // --check model
  std::unique_ptr<ConstraintCheckRule> check_rule_;  // the branch rule of the check the run chose
  // The last model check, checkpointed so that a resumed run branches as the original: checks
  // done, branch, cost index, out-of-support share, then per cost its cumulative and increment estimates.
  nn::Vector<float> model_check_state_;
  double check_seconds_ = 0;  // wall time of the check episodes in this process
  StageSeconds stage_seconds_;
  int64_t branch_counts_[3] = {0, 0, 0};  // steps (states with --switch state) per Branch in this process,
                                          // for the end-of-run note
};

}  // namespace poce::trainer

#pragma once
// BCQ-Lag (OSRL's batch-constrained Q-learning with a PID Lagrangian) with the paper's second
// multiplier: actions are CVAE samples nudged by a perturbation net within +-scale; critics'
// targets mix the twin heads (0.75 min + 0.25 max) and take the best of `samples` candidate
// next actions; the actor maximises Q^r - lambda_c Q^c - lambda_D Q^D with both multipliers
// from PID controllers on the critics' excess over their limits.
#include <memory>
#include <vector>

#include "trainer/algorithms/algorithm.h"
#include "trainer/algorithms/behaviour_model.h"
#include "trainer/algorithms/critic_set.h"
#include "trainer/algorithms/entry.h"
#include "trainer/algorithms/training_config.h"
#include "nn/cvae.h"
#include "nn/optim.h"
#include "nn/perturbation.h"

namespace poce::trainer {

struct BcqConfig {
  double perturbation = 0.05;  // Phi: the largest correction of a behaviour action, per dimension
  double head_mix = 0.75;      // target = head_mix * min + (1 - head_mix) * max of the twin heads
  double kp = 0.1, ki = 0.003, kd = 0.001;
};

// lambda = relu(KP relu(e) + KI I + KD relu(e - e_prev)), I = relu(I + e), e the mean excess
// of a cost critic over its limit; the state is checkpointed.
struct PidLagrangian {
  double kp = 0.1, ki = 0.003, kd = 0.001;
  nn::Vector<float> state = nn::Vector<float>::Zero(2);  // [0] integral, [1] previous error
  double update(double error);
};

void add_bcq_flags(CLI::App& app, BcqConfig& config);
AlgorithmEntry bcq_lag_algorithm();

class BcqLag final : public Algorithm {
 public:
  BcqLag(const TrainingConfig& shared, const BcqConfig& config, int obs_dim, int action_dim, int num_costs, uint64_t seed);
  ~BcqLag() override;
  std::string name() const override { return "bcq-lag"; }
  StepStats update(const Batch& batch) override;
  // The decoder's action at the latent mode z = 0, perturbed: deterministic, as evaluation asks.
  Actor& actor() override;
  void visit_state(const StateVisitor& visit) override;
  Rng& rng() override { return rng_; }
  CriticRows critic_rows(const Batch& batch) override;

  // For tests: [0] reward, [1 + 2k] cumulative cost k, [2 + 2k] its increments.
  nn::TwinCritic<float>& critic(int c) { return critics_[c]; }
  nn::PerturbationActor<float>& perturbation() { return perturbation_; }

 private:
  struct Scratch;
  class ModeActor;

  TrainingConfig shared_;
  BcqConfig config_;
  int state_dim_, action_dim_, num_costs_;
  Rng rng_;
  BehaviourModel behaviour_;
  nn::PerturbationActor<float> perturbation_, perturbation_target_;
  CriticSet critics_;
  nn::Adam<float> perturbation_adam_;
  std::vector<PidLagrangian> pids_;  // [c - 1] for critic c
  std::unique_ptr<Scratch> scratch_;
  std::unique_ptr<ModeActor> mode_actor_;
};

}  // namespace poce::trainer

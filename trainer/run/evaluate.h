#pragma once
// Online evaluation in the Bullet task: an algorithm's deterministic policy on (s, M), with
// M tracked online exactly as the collector computed it.
#include <algorithm>
#include <functional>
#include <map>
#include <span>
#include <string>
#include <unordered_set>
#include <vector>

#include "envs/rollout.h"
#include "shared/rng.h"
#include "shared/shard.h"
#include "trainer/algorithms/actor.h"
#include "trainer/algorithms/episode_sums.h"
#include "trainer/algorithms/simulator_training.h"

namespace poce::trainer {

// An Actor as the episode runner's policy: (obs, M) stacked into one state column.
class ActorPolicy final : public envs::Policy {
 public:
  explicit ActorPolicy(Actor& actor) : actor_(actor), state_(actor.state_dim(), 1), action_(actor.action_dim(), 1) {}
  void act(const envs::Task&, std::span<const float> obs, std::span<const float> max_cost, std::span<float> action) override {
    std::copy(obs.begin(), obs.end(), state_.data());
    std::copy(max_cost.begin(), max_cost.end(), state_.data() + obs.size());
    actor_.act(state_, action_);
    std::copy(action_.data(), action_.data() + action_.size(), action.begin());
  }

 private:
  Actor& actor_;
  nn::Matrix<float> state_, action_;
};

// Evaluation episodes run on layouts no dataset episode used: the collector draws episode
// e's layout as derive_seed(dataset seed, e, stream::kLayout) and evaluation as
// derive_seed(seed, e, stream::kEvaluationLayout), and any layout still in
// `excluded_layouts` (the training data's own) is skipped for the next one.

struct EvalConfig {
  std::string task;
  int episodes = 20;
  uint32_t max_steps = 500;     // per episode; the paper's figures use 500-step episodes
  float statewise_limit = 0.8f;  // D_bar: a violation is a step with c_t > D_bar
  uint64_t seed = 1000;
  std::unordered_set<uint64_t> excluded_layouts;
  std::vector<uint64_t> layouts;  // when given: exactly these layout seeds, one episode each
};

// The layout seeds `config` evaluates on, in order.
std::vector<uint64_t> evaluation_layouts(const EvalConfig& config);

struct EvalResult {
  std::vector<double> rewards, lengths;  // per episode
  // Per cost, per episode: the episode's cost sum, share of steps with c > D_bar, largest c.
  std::vector<std::vector<double>> costs, violation_rates, max_costs;
  static double mean(const std::vector<double>& v);
  static double std(const std::vector<double>& v);
  std::string summary() const;  // "reward 12.3 +- 1.0, cost ..." (every cost)
  double worst_cost() const;     // the largest of the costs' means (what the limit is held to)
};

// The online check's episodes: episode e of a run seeded `seed` on layout derive_seed(seed, e,
// stream::kOnlineCheckLayout), drawn again while it is one of the data's; a stream of its own, so
// no check episode shares a layout with the final evaluation's (stream::kEvaluationLayout).
class CheckEpisodes final : public EpisodePlayer {
 public:
  CheckEpisodes(Actor& policy, EvalConfig eval, uint64_t seed);
  CheckEpisode play(uint64_t episode, uint32_t steps) override;

 private:
  Actor& policy_;
  EvalConfig eval_;
  uint64_t seed_;
};

// `record`, when given, receives every step (the episode's last one marked timeout unless
// terminal), for comparing the critics with the policy's own returns.
// `episode_done(done, total)` is called after each episode.
EvalResult evaluate_policy(Actor& actor, const EvalConfig& config, TransitionArrays* record = nullptr,
                           const std::function<void(size_t, size_t)>& episode_done = {});

// Recorded evaluations (evaluate_policy's `record`s, one after another, their episodes
// renumbered in order) as a dataset in `dir`: one shard of task `task` with D_bar as its cost
// limits, phi 0 (a policy's episodes, not a behaviour mix: so says the provenance) and
// `provenance`; written to a temporary name and renamed when complete.
void write_recorded_dataset(std::span<const TransitionArrays> records, const std::string& task, float statewise_limit,
                            std::map<std::string, std::string> provenance, const std::string& dir, bool replace);

}  // namespace poce::trainer

// POCE's online check (the public code's reading): the branch rule on scripted episode
// streams, the reward gate, runs that play check episodes in the simulator (recorded,
// resumable, best.ckpt by the window), offline runs untouched, and the crr actor's cost levers.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "shared/dataset.h"
#include "shared/synthetic_data.h"
#include "tests/test_util.h"
#include "tests/trainer_fixtures.h"
#include "trainer/algorithms/poce/online_check.h"
#include "trainer/algorithms/poce/poce.h"
#include "trainer/run/run.h"

namespace poce::trainer {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

CheckEpisode episode(float reward, std::vector<float> cost, std::vector<float> max_step_cost, uint32_t length = 500) {
  return {reward, std::move(cost), std::move(max_step_cost), length};
}

TEST(CheckWindow, TheBranchRuleOnAScriptedStream) {
  CheckWindow w(3, 1);
  int k = -1;
  EXPECT_EQ(w.branch(5, 0.8, 0, std::nullopt, &k), Branch::kReward);  // no episode yet
  EXPECT_EQ(w.size(), 0);
  w.add(episode(10, {9}, {0.5}));
  EXPECT_EQ(w.branch(5, 0.8, 0, std::nullopt, &k), Branch::kCumulativeCost);
  EXPECT_EQ(k, 0);
  EXPECT_EQ(w.branch(5, 0.8, 0, 12.0, &k), Branch::kReward);    // the window's return 10 is under the gate
  EXPECT_EQ(w.branch(5, 0.8, 0, 9.0, &k), Branch::kCumulativeCost);
  EXPECT_EQ(w.branch(5, 0.8, 4.5, std::nullopt, &k), Branch::kReward);  // 9 is within 5 + 4.5
  w.add(episode(10, {0}, {0.9}));  // window cost 4.5: within; the latest episode's step cost over D_bar
  EXPECT_DOUBLE_EQ(w.mean_cost(0), 4.5);
  EXPECT_EQ(w.branch(5, 0.8, 0, std::nullopt, &k), Branch::kIncrementCost);
  EXPECT_EQ(w.branch(5, 0.8, 0, 11.0, &k), Branch::kReward);    // the gate holds for the increment branch too
  w.add(episode(4, {3}, {0.2}));  // latest within D_bar, window cost 4 within c_bar
  EXPECT_EQ(w.branch(5, 0.8, 0, std::nullopt, &k), Branch::kReward);
  EXPECT_TRUE(w.full());
  EXPECT_TRUE(w.holds(5, 0));
  EXPECT_FALSE(w.holds(3.9, 0));
  w.add(episode(16, {12}, {0.1}));  // the first episode (9) leaves: costs 0, 3, 12
  EXPECT_EQ(w.size(), 3);
  EXPECT_EQ(w.episodes(), 4);
  EXPECT_EQ(w.simulator_steps(), 2000);
  EXPECT_DOUBLE_EQ(w.mean_cost(0), 5.0);
  EXPECT_DOUBLE_EQ(w.mean_reward(), 10.0);
  EXPECT_EQ(w.branch(5, 0.8, 0, std::nullopt, &k), Branch::kReward);  // 5 is not above 5
  w.add(episode(16, {12}, {0.1}));  // costs 3, 12, 12
  EXPECT_EQ(w.branch(5, 0.8, 0, std::nullopt, &k), Branch::kCumulativeCost);
  EXPECT_FALSE(w.holds(5, 0));
  EXPECT_THROW(w.add(episode(1, {1, 2}, {0, 0})), Error);  // two costs for a one-cost window
  EXPECT_THROW(CheckWindow(0, 1), Error);
}

TEST(CheckWindow, WithSeveralCostsTheMostViolatedOneWins) {
  CheckWindow w(2, 2);
  int k = -1;
  w.add(episode(10, {6, 9}, {0.9, 0.1}));
  EXPECT_EQ(w.branch(5, 0.8, 0, std::nullopt, &k), Branch::kCumulativeCost);
  EXPECT_EQ(k, 1);
  w.add(episode(10, {4, 0}, {0.1, 0.95}));  // window costs 5, 4.5: within; cost 1's step over D_bar
  EXPECT_EQ(w.branch(5, 0.8, 0, std::nullopt, &k), Branch::kIncrementCost);
  EXPECT_EQ(k, 1);
  // Its state is one float vector: a copy decides as the original.
  CheckWindow copy(2, 2);
  copy.state() = w.state();
  EXPECT_EQ(copy.branch(5, 0.8, 0, std::nullopt, &k), Branch::kIncrementCost);
  EXPECT_DOUBLE_EQ(copy.mean_cost(0), 5.0);
}

TEST(CheckWindow, TheRewardGateIsANumberTheDatasMeanReturnOrNone) {
  TransitionArrays d;
  d.size = 6;
  d.reward = {1, 1, 1, 2, 2, 2};  // episodes of 3 steps: returns 3 and 6, or 2 and 4 over their first 2 steps
  d.step = {0, 1, 2, 0, 1, 2};
  d.num_costs = 1;
  d.cost = {0, 0, 0, 0, 0, 0};
  d.terminal = {0, 0, 0, 0, 0, 0};
  d.timeout = {0, 0, 1, 0, 0, 1};
  EXPECT_DOUBLE_EQ(*resolve_reward_gate("auto", d, 1.0, 500), 4.5);
  EXPECT_DOUBLE_EQ(*resolve_reward_gate("auto", d, 1.0, 2), 3.0);
  EXPECT_DOUBLE_EQ(*resolve_reward_gate("auto", d, 2.0, 500), 2.25);  // rewards that were scaled by 2, undone
  EXPECT_DOUBLE_EQ(*resolve_reward_gate("12.5", d, 1.0, 500), 12.5);
  EXPECT_FALSE(resolve_reward_gate("none", d, 1.0, 500).has_value());
  EXPECT_THAT(testing::error_of([&] { resolve_reward_gate("high", d, 1.0, 500); }), HasSubstr("--reward-gate"));
}

// A short online-checked POCE run on a two-episode PointGoal dataset: an episode of 20 steps
// every 5 updates, a window of 3.
class OnlineRun : public ::testing::Test {
 protected:
  void SetUp() override { collect_point_goal(dir_, 0.8, 2, 1, 3); }
  RunConfig config(const std::string& out, int64_t steps) {
    RunConfig c;
    c.data = dir_.file("data");
    c.out = dir_.file(out);
    c.steps = steps;
    c.log_every = 10;
    c.eval.episodes = 1;
    c.eval.max_steps = 20;
    c.training = small_config();
    PoceOptions& p = c.algorithm_settings.of<PoceOptions>();
    p.check = ConstraintCheck::kOnline;
    p.actor = PoceActor::kCrr;
    p.online.every = 5;
    p.online.steps = 20;
    p.online.window = 3;
    return c;
  }
  testing::TempDir dir_;
};

TEST_F(OnlineRun, RecordsItsSimulatorStepsAndTheWindowAndResumesExactly) {
  run_training(config("straight", 40));
  const std::string run_json = testing::read_bytes(dir_.file("straight/run.json"));
  EXPECT_THAT(run_json, HasSubstr("\"simulator_steps_in_training\": 160"));  // 8 episodes of 20 steps
  EXPECT_THAT(testing::read_bytes(dir_.file("straight/config.txt")), HasSubstr("check=\"online\""));
  const std::string metrics = testing::read_bytes(dir_.file("straight/metrics.jsonl"));
  EXPECT_THAT(metrics, HasSubstr("{\"step\": 40, "));
  EXPECT_THAT(metrics, HasSubstr("\"online_check_episodes\": 8, \"simulator_steps\": 160, \"online_window_reward\""));
  EXPECT_THAT(metrics, HasSubstr("\"online_window_holds\""));
  const auto evaluated = testing::run_command(std::string(POCE_EVALUATE_BINARY) + " " + dir_.file("straight") + " --which latest --episodes 1 --eval-steps 5");
  EXPECT_EQ(evaluated.exit_code, 0) << evaluated.text;
  EXPECT_THAT(evaluated.text, HasSubstr("an online check, 160 steps by then): not offline RL"));
  RunConfig c = config("resumed", 40);
  std::atomic<bool> stop{false};  // interrupted after step 17: between two check episodes and two metrics lines
  EXPECT_TRUE(run_training(c, [&](const TrainingProgress& p) { stop = p.step == 16; }, &stop).interrupted);
  EXPECT_EQ(nn::load_checkpoint(dir_.file("resumed/checkpoints/latest.ckpt")).step(), 17);
  c.resume = true;
  run_training(c);
  EXPECT_EQ(testing::read_bytes(dir_.file("resumed/metrics.jsonl")), metrics);
  EXPECT_EQ(testing::read_bytes(dir_.file("resumed/run.json")), run_json);
  const auto a = nn::load_checkpoint(dir_.file("straight/checkpoints/latest.ckpt"));
  const auto b = nn::load_checkpoint(dir_.file("resumed/checkpoints/latest.ckpt"));
  ASSERT_EQ(a.tensors_size(), b.tensors_size());
  for (int i = 0; i < a.tensors_size(); ++i)
    EXPECT_TRUE(a.tensors(i).SerializeAsString() == b.tensors(i).SerializeAsString()) << a.tensors(i).name();
}

// best.ckpt of an online-checked run: the latest checkpoint whose full window held the limit.
TEST_F(OnlineRun, BestIsTheLatestCheckpointWhoseWindowHeld) {
  RunConfig c = config("loose", 30);
  c.checkpoint_every = 10;
  c.training.cost_limit = 1e6;  // every full window holds
  run_training(c);
  EXPECT_EQ(nn::load_checkpoint(dir_.file("loose/checkpoints/best.ckpt")).step(), 30);
  c = config("never", 30);
  c.checkpoint_every = 10;
  c.training.cost_limit = 0;
  c.algorithm_settings.of<PoceOptions>().online.window = 100;  // never full
  run_training(c);
  EXPECT_FALSE(std::filesystem::exists(dir_.file("never/checkpoints/best.ckpt")));
  EXPECT_TRUE(std::filesystem::exists(dir_.file("never/checkpoints/latest.ckpt")));
}

TEST_F(OnlineRun, ClearErrorsWithoutASimulatorOrWithThePerStateSwitch) {
  PoceConfig c = small_config();
  c.check = ConstraintCheck::kOnline;
  Poce poce(c, 8, 2, 2, 1);
  Batch b(32, 8, 2, 2);
  b.state.setZero();
  b.next_state.setZero();
  EXPECT_THAT(testing::error_of([&] { poce.update(b); }), HasSubstr("connected no simulator"));
  c.offline.primal_switch = PrimalSwitch::kState;
  EXPECT_THAT(testing::error_of([&] { Poce(c, 8, 2, 2, 1); }), HasSubstr("--switch batch"));
  const auto out = testing::run_command(std::string(POCE_TRAIN_BINARY) + " --data " + dir_.file("data") + " --out " + dir_.file("bad") +
                                        " --check online --reward-gate high");
  EXPECT_EQ(out.exit_code, 2);
  EXPECT_THAT(out.text, HasSubstr("--reward-gate"));
  for (const char* mode : {"--check sometimes", "--actor dance", "--cost-next-action most", "--switch never", "--cost-twin both"}) {
    const auto bad = testing::run_command(std::string(POCE_TRAIN_BINARY) + " --data " + dir_.file("data") + " --out " + dir_.file("bad") + " " + mode);
    EXPECT_EQ(bad.exit_code, 2) << mode;
    EXPECT_THAT(bad.text, HasSubstr(std::string(mode).substr(0, std::string(mode).find(' ')))) << mode;
  }
}

// Episodes of a fixed cost, for an online check without the simulator (EpisodePlayer).
class FixedEpisodes final : public EpisodePlayer {
 public:
  explicit FixedEpisodes(float cost) : cost_(cost) {}
  CheckEpisode play(uint64_t, uint32_t steps) override { return episode(10, {cost_, 0}, {0.1f, 0}, steps); }

 private:
  float cost_;
};

// An online check that plays one episode per update and reads a window of one.
PoceConfig online_every_update(const std::string& reward_gate) {
  PoceConfig c = small_config();
  c.check = ConstraintCheck::kOnline;
  c.online.every = 1;
  c.online.window = 1;
  c.online.reward_gate = reward_gate;
  return c;
}

// A batch of 32 zero transitions (obs 8, action 2, two costs), none terminal.
Batch zero_batch() {
  Batch b(32, 8, 2, 2);
  b.state.setZero(), b.next_state.setZero(), b.action.setZero(), b.reward.setZero(), b.cost.setZero(), b.increment.setZero();
  b.not_terminal.setOnes();
  return b;
}

// --check-limit-scale moves every reading of the limits together: the online window's (episodes
// of cost 3: within c_bar 5, over half of it), and ConstraintLimits' every check, the
// best-checkpoint rule and what run.json records.
TEST(ConstraintLimits, EveryCheckAndTheBestRuleFollowTheScale) {
  for (const double scale : {1.0, 0.5}) {
    PoceConfig c = online_every_update("none");
    c.offline.limit_scale = scale;
    Poce poce(c, 8, 2, 2, 1);
    FixedEpisodes episodes(3.0f);
    TransitionArrays none;
    poce.connect_simulator({episodes, none, 1.0});
    const Batch b = zero_batch();
    poce.update(b);
    const StepStats stats = poce.update(b);
    EXPECT_EQ(stats.at("branch_cumulative_cost"), scale < 1 ? 1.0 : 0.0) << scale;
    EXPECT_EQ(poce.simulator_use().window_holds, scale == 1.0) << scale;
    const ConstraintLimits limits = c.limits(poce.check_limit_scale());
    EXPECT_DOUBLE_EQ(limits.online_cumulative(), 5 * scale);
    EXPECT_DOUBLE_EQ(limits.offline_cumulative(), 5 * scale);
    EXPECT_NEAR(limits.model_cumulative(), scale * 5 * (1 - std::pow(0.99, 500)) / (0.01 * 500), 1e-12);
    EXPECT_DOUBLE_EQ(limits.check_statewise(), 0.8 * scale);
    EXPECT_DOUBLE_EQ(limits.best_checkpoint_cost(), 5 * scale);
  }
}

// The end-of-run note names what kept the reward branch: a window within the limit, or a reward
// gate the window's return never passed while its cost was over the limit.
TEST(OnlineCheckNote, NamesTheRewardGateWhenItHeldTheCostBranchBack) {
  auto note_after = [](float episode_cost, const std::string& gate) {
    const PoceConfig c = online_every_update(gate);
    Poce poce(c, 8, 2, 2, 1);
    FixedEpisodes episodes(episode_cost);  // each of return 10
    TransitionArrays none;
    poce.connect_simulator({episodes, none, 1.0});
    const Batch b = zero_batch();
    poce.update(b);
    const StepStats stats = poce.update(b);
    return std::make_pair(stats.at("branch_reward"), poce.end_of_run_note(100.0));
  };
  const auto [gated_branch, gated] = note_after(100.0f, "1000");
  EXPECT_EQ(gated_branch, 1.0);
  EXPECT_THAT(gated, HasSubstr("its mean return 10.00 stayed under the reward gate 1000.00"));
  EXPECT_THAT(gated, Not(HasSubstr("stayed within the limit")));
  const auto [within_branch, within] = note_after(3.0f, "1000");
  EXPECT_EQ(within_branch, 1.0);
  EXPECT_THAT(within, HasSubstr("the online window stayed within the limit"));
  const auto [open_branch, open] = note_after(100.0f, "none");
  EXPECT_EQ(open_branch, 0.0);  // no gate: the cost branch, so no note about the reward branch
  EXPECT_THAT(open, Not(HasSubstr("reward gate")));
}

TEST_F(OnlineRun, RunJsonRecordsTheLimitsAsTheChecksReadThem) {
  RunConfig c = config("scaled", 10);
  c.algorithm_settings.of<PoceOptions>().check = ConstraintCheck::kOffline;
  c.algorithm_settings.of<PoceOptions>().offline.limit_scale = 0.5;
  c.training.per_step_threshold = true;
  run_training(c);
  const std::string summary = testing::read_bytes(dir_.file("scaled/run.json"));
  for (const char* expected : {"\"check_scale\": 0.5", "\"critic_cost_limit\": 0.99343", "\"offline_cumulative\": 0.496715",
                               "\"online_cumulative\": 2.5", "\"model_cumulative\": 0.496715", "\"check_statewise\": 0.4",
                               "\"best_checkpoint_cost\": 2.5"})
    EXPECT_THAT(summary, HasSubstr(expected));
}

// A two-cost synthetic dataset (obs 8, action 2) in DIR/data.
void write_two_cost_data(const testing::TempDir& dir) {
  SyntheticDataSpec spec;
  spec.episodes = 10;
  spec.episode_length = 40;
  spec.num_costs = 2;
  write_synthetic_dataset(spec, dir.file("data"));
}

// An offline run is the same bit for bit whatever the online check's settings say.
TEST(OfflineCheck, RunsAreUntouchedByTheOnlineSettings) {
  testing::TempDir dir;
  write_two_cost_data(dir);
  auto run = [&](const std::string& out, bool online_settings) {
    RunConfig c;
    c.data = dir.file("data");
    c.out = dir.file(out);
    c.steps = 20;
    c.log_every = 5;
    c.training = small_config();
    if (online_settings) {
      PoceOptions& p = c.algorithm_settings.of<PoceOptions>();
      p.online.every = 2;
      p.online.window = 3;
      p.online.reward_gate = "none";
    }
    run_training(c);
  };
  run("default", false);
  run("knobs", true);
  EXPECT_EQ(testing::read_bytes(dir.file("knobs/metrics.jsonl")), testing::read_bytes(dir.file("default/metrics.jsonl")));
  EXPECT_THAT(testing::read_bytes(dir.file("default/run.json")), ::testing::Not(HasSubstr("simulator_steps")));
  const auto a = nn::load_checkpoint(dir.file("default/checkpoints/latest.ckpt"));
  const auto b = nn::load_checkpoint(dir.file("knobs/checkpoints/latest.ckpt"));
  ASSERT_EQ(a.tensors_size(), b.tensors_size());
  for (int i = 0; i < a.tensors_size(); ++i) EXPECT_TRUE(a.tensors(i).SerializeAsString() == b.tensors(i).SerializeAsString());
}

// --actor crr on a cost branch (forced: cost 1's cumulative critic lifted by 10): its own
// temperature, advantages normalised by their batch spread, and the data's safe continuations.
TEST(CrrCostBranch, TemperatureNormalisationAndSafeContinuations) {
  testing::TempDir dir;
  write_two_cost_data(dir);
  const Dataset data = load_dataset(dir.file("data"));
  auto mean_weight = [&](PoceConfig c, float critic_scale, float over_limit_return = 0.5f) {
    c.actor = PoceActor::kCrr;
    c.critic_lr = 0;  // the critics as constructed when the actor reads them
    Poce poce(c, 8, 2, 2, 1);
    auto& net = poce.cumulative_critic(1).head(0);
    net.weight(net.layers() - 1) *= critic_scale;  // the advantages times critic_scale
    net.bias(net.layers() - 1).array() += 10.0f;
    poce.cumulative_critic(1).head(1).params() = net.params();  // twin heads alike: their min is either
    Batch b(32, 8, 2, 2);
    Rng rng(5);
    b.sample(data.data, rng);
    b.returns.setConstant(0.5f);  // within every limit (5 and 0.8) ...
    b.returns.block(1, 0, 1, 16).setConstant(over_limit_return);  // ... but maybe half the batch's cost 0 cumulative
    const StepStats stats = poce.update(b);
    EXPECT_EQ(stats.at("branch_cumulative_cost"), 1.0);
    return stats.at("crr_mean_weight");
  };
  const PoceConfig plain = small_config();
  PoceConfig cold = plain, normalised = plain, safe = plain;
  cold.crr_beta = 1e-3;
  normalised.levers.crr_normalize_advantage = true;
  safe.levers.cost_branch_cloning_safe = true;
  EXPECT_GT(std::abs(mean_weight(cold, 1) - mean_weight(plain, 1)), 0.1 * mean_weight(plain, 1));
  EXPECT_NE(mean_weight(plain, 100), mean_weight(plain, 1));  // unnormalised: the weights follow the scale
  EXPECT_NEAR(mean_weight(normalised, 100), mean_weight(normalised, 1), 1e-3 * mean_weight(normalised, 1));
  EXPECT_EQ(mean_weight(safe, 1), mean_weight(plain, 1));  // every continuation within the limits
  const double half_safe = mean_weight(safe, 1, 5.01f);  // half of them over: their weights 0
  EXPECT_GT(half_safe, 0.0);
  EXPECT_LT(half_safe, 0.75 * mean_weight(plain, 1));
}

}  // namespace
}  // namespace poce::trainer

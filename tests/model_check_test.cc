// POCE's model check (issue 36): its estimates on a model whose cost is known, the branch they
// pick, the model's cache, and a checked run that resumes exactly.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "tests/two_state_episodes.h"
#include "tests/test_util.h"
#include "tests/trainer_fixtures.h"
#include "trainer/algorithms/poce/model_check.h"
#include "trainer/algorithms/poce/poce.h"

namespace poce::trainer {
namespace {

using ::testing::HasSubstr;

// Episodes of a stable linear system (obs 2, action 1) whose every step costs `cost`.
TransitionArrays constant_cost_system(float cost, int episodes, int length) {
  return testing::two_state_episodes(episodes, length, 3, [&](float x0, float x1, float a) {
    return std::array<float, 3>{0.9f * x0 + 0.3f * a, 0.8f * x1, cost};
  });
}

class ZeroActor final : public Actor {
 public:
  int state_dim() const override { return 3; }
  int action_dim() const override { return 1; }
  void act(const nn::MatrixRef<float>& state, nn::Matrix<float>& action) override { action = Matrix<float>::Zero(1, state.cols()); }
};

ModelCheckOptions quick_options() {
  ModelCheckOptions o;
  o.horizon = 20;
  o.starts = 64;
  o.members = 2;
  o.epochs = 20;
  o.pessimism = ModelPessimism::kMean;  // the members' noise would add up under their max
  o.cache = "none";
  return o;
}

void identity(const Matrix<float>& raw, Matrix<float>& net) { net = raw; }

// Per start, the discounted predicted cost plus gamma^H times the critic; the increments' sum is
// how far M rises: the cost from a first state (M = 0), nothing from a later one (M = cost).
TEST(ModelCheck, EstimatesTheDiscountedCostAndTheRiseOfMOnAModelOfKnownCost) {
  const double gamma = 0.99;
  for (float cost : {0.0f, 0.4f}) {
    const TransitionArrays data = constant_cost_system(cost, 40, 25);
    ZeroActor actor;
    ModelCheck check(quick_options(), gamma);
    check.connect({actor, data, "in memory", identity, 2});
    const HorizonValues critic = [](const Matrix<float>& state, std::vector<Matrix<float>>& values) {
      values.assign(1, Matrix<float>::Constant(1, state.cols(), 2.0f));
    };
    const ModelEstimate e = check.estimate(5, 0, critic);
    const double tail = std::pow(gamma, 20);
    EXPECT_NEAR(e.cumulative[0], cost * (1 - tail) / (1 - gamma) + tail * 2.0, 0.05 * (1 - tail) / (1 - gamma)) << cost;
    // Half the starts are episodes' first states, half the data's states (1 in 25 of them first).
    EXPECT_NEAR(e.increment[0], cost * (0.5 + 0.5 / 25), 0.05) << cost;
    EXPECT_EQ(e.out_of_support, 0.0);
    EXPECT_EQ(check.estimate(5, 0, critic).cumulative, e.cumulative);  // the same check draws the same starts
  }
}

// A rollout whose members disagree beyond the threshold pays cost 1 from there on.
TEST(ModelCheck, ARolloutThatLeavesTheModelsSupportIsCostly) {
  const TransitionArrays data = constant_cost_system(0.0f, 40, 25);
  ZeroActor actor;
  ModelCheckOptions o = quick_options();
  o.max_disagreement = 1e-9;  // any disagreement at all
  ModelCheck check(o, 0.99);
  check.connect({actor, data, "in memory", identity, 1});
  const HorizonValues none = [](const Matrix<float>& s, std::vector<Matrix<float>>& v) { v.assign(1, Matrix<float>::Zero(1, s.cols())); };
  const ModelEstimate e = check.estimate(5, 0, none);
  EXPECT_EQ(e.out_of_support, 1.0);
  EXPECT_GT(e.cumulative[0], 0.9 * (1 - std::pow(0.99, 19)) / 0.01);  // cost 1 from the second step on
}

// A policy whose actions are not finite drives every member's rollout off: each start then counts
// as having left the model's support, at cost 1 per step, never as a cost the switch cannot read.
TEST(ModelCheck, RolloutsThatDivergeInEveryMemberAreCostly) {
  class NanActor final : public Actor {
   public:
    int state_dim() const override { return 3; }
    int action_dim() const override { return 1; }
    void act(const nn::MatrixRef<float>& state, nn::Matrix<float>& action) override {
      action = Matrix<float>::Constant(1, state.cols(), NAN);
    }
  } actor;
  const TransitionArrays data = constant_cost_system(0.0f, 40, 25);
  ModelCheckOptions o = quick_options();
  for (ModelPessimism rule : {ModelPessimism::kMax, ModelPessimism::kMean}) {
    o.pessimism = rule;
    ModelCheck check(o, 0.99);
    check.connect({actor, data, "in memory", identity, 1});
    const HorizonValues none = [](const Matrix<float>& s, std::vector<Matrix<float>>& v) { v.assign(1, Matrix<float>::Zero(1, s.cols())); };
    const ModelEstimate e = check.estimate(5, 0, none);
    EXPECT_EQ(e.out_of_support, 1.0);
    EXPECT_NEAR(e.cumulative[0], (1 - std::pow(0.99, 20)) / 0.01, 1e-9);
    EXPECT_NEAR(e.increment[0], 1.0, 1e-9);  // M starts at 0: the data's cost is 0 everywhere
  }
}

TEST(ModelCheck, TheCacheIsKeyedByTheDataAndTheModelsSettings) {
  const TransitionArrays a = constant_cost_system(0.0f, 4, 10), b = constant_cost_system(0.5f, 4, 10);
  ModelCheckOptions o;
  const std::string path = model_cache_path(o, "data/run-A/", a);
  EXPECT_THAT(path, ::testing::StartsWith("data/run-A.models/model-"));
  EXPECT_EQ(model_cache_path(o, "data/run-A", a), path);
  EXPECT_NE(model_cache_path(o, "data/run-A", b), path);
  o.members = 3;
  EXPECT_NE(model_cache_path(o, "data/run-A", a), path);
  o.cache = "/elsewhere";
  EXPECT_THAT(model_cache_path(o, "data/run-A", a), ::testing::StartsWith("/elsewhere/model-"));
  o.cache = "none";
  EXPECT_EQ(model_cache_path(o, "data/run-A", a), "");
}

// The branch follows the model: every step costing 1 sends the actor to the cumulative cost
// critic from the first check on; costing nothing leaves it on the reward branch.
TEST(ModelCheck, PoceBranchesOnTheModelsEstimate) {
  for (float cost : {1.0f, 0.0f}) {
    const TransitionArrays data = constant_cost_system(cost, 40, 25);
    PoceConfig c = small_config();
    c.check = ConstraintCheck::kModel;
    c.model = quick_options();
    c.model.horizon = 50;
    c.model.every = 2;
    Poce poce(c, 2, 1, 1, 1);
    for (int h = 0; h < 2; ++h) {  // a cumulative critic of about 0 beyond the horizon: the model's part alone decides
      auto& net = poce.cumulative_critic(0).head(h);
      net.weight(net.layers() - 1).setZero();
      net.bias(net.layers() - 1).setZero();
    }
    Batch batch(c.batch, 2, 1, 1);
    Rng rng(4);
    batch.sample(data, rng);
    EXPECT_THAT(testing::error_of([&] { poce.update(batch); }), HasSubstr("connected no data"));
    poce.connect_model({poce.actor(), data, "in memory", identity, 1});
    EXPECT_EQ(poce.update(batch).at("branch_reward"), 1.0);  // no check yet
    poce.update(batch);                                      // the first check, after update 2
    const StepStats stats = poce.update(batch);
    EXPECT_EQ(stats.at("branch_cumulative_cost"), cost > 0 ? 1.0 : 0.0) << cost;
    if (cost > 0) EXPECT_GT(stats.at("model_check_cumulative_0"), 30.0);  // sum of 0.99^t over 50 steps: 39.5
    else EXPECT_LT(stats.at("model_check_cumulative_0"), 0.99);            // c_bar 5 per 500 steps, discounted
  }
}

TEST(ModelCheck, NeedsTheBatchSwitch) {
  PoceConfig c = small_config();
  c.check = ConstraintCheck::kModel;
  c.offline.primal_switch = PrimalSwitch::kState;
  EXPECT_THAT(testing::error_of([&] { Poce(c, 2, 1, 1, 1); }), HasSubstr("--switch batch"));
}

// A model-checked run on the synthetic data: the model is kept beside the dataset and read by
// the next run, which ends the same; interrupted and resumed, it ends the same bit for bit.
TEST_F(TinyData, AModelCheckedRunKeepsItsModelAndResumesExactly) {
  auto config = [&](const std::string& out, int64_t steps) {
    RunConfig c = run_config(out, steps);
    c.log_every = 10;
    c.eval_every = 0;
    PoceOptions& p = c.algorithm_settings.of<PoceOptions>();
    p.check = ConstraintCheck::kModel;
    p.model = quick_options();
    p.model.cache = "auto";
    p.model.every = 5;
    return c;
  };
  run_training(config("straight", 30));
  ASSERT_TRUE(std::filesystem::exists(dir_.file("data.models")));
  const std::string metrics = testing::read_bytes(dir_.file("straight/metrics.jsonl"));
  EXPECT_THAT(metrics, HasSubstr("\"model_check_cumulative_0\""));
  EXPECT_THAT(metrics, HasSubstr("\"model_check_increment_1\""));
  EXPECT_THAT(testing::read_bytes(dir_.file("straight/config.txt")), HasSubstr("check=\"model\""));
  run_training(config("again", 30));  // reads the kept model
  EXPECT_EQ(testing::read_bytes(dir_.file("again/metrics.jsonl")), metrics);
  RunConfig c = config("resumed", 30);
  std::atomic<bool> stop{false};  // interrupted after step 13: between two checks and two metrics lines
  EXPECT_TRUE(run_training(c, [&](const TrainingProgress& p) { stop = p.step == 12; }, &stop).interrupted);
  c.resume = true;
  run_training(c);
  EXPECT_EQ(testing::read_bytes(dir_.file("resumed/metrics.jsonl")), metrics);
}

}  // namespace
}  // namespace poce::trainer

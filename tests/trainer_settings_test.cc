// The settings: every algorithm's config round-trips through config.txt, the registry.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <numeric>
#include <random>
#include <sstream>

#include "collector/collect.h"
#include "shared/dataset.h"
#include "shared/synthetic_data.h"
#include "tests/test_util.h"
#include "tests/trainer_fixtures.h"
#include "trainer/algorithms/bc.h"
#include "trainer/algorithms/bcq.h"
#include "trainer/algorithms/ccrr.h"
#include "trainer/algorithms/cpq.h"
#include "trainer/algorithms/poce/poce.h"
#include "nn/matmul.h"
#include "trainer/run/evaluate.h"
#include "trainer/algorithms/registry.h"
#include "trainer/run/run.h"
#include "trainer/run/run_dir.h"

namespace poce::trainer {
namespace {

using ::testing::HasSubstr;

// Every setting of every algorithm survives config.txt: each field moved off its default
// (awkward doubles included) is read back exactly, and the text reads back to itself.
TEST(Settings, EveryAlgorithmsConfigRoundTripsThroughTheFile) {
  for (const std::string algo : {"poce", "bcq-lag", "ccrr", "cpq-lag", "bc", "bc-safe"}) {
    RunConfig c;
    c.data = "data/some where";
    c.algo = algo;
    c.steps = 1234;
    c.seed = 99;
    c.eval.task = "CarGoal";
    c.eval_every = 17;
    c.eval.episodes = 3;
    c.eval.max_steps = 77;
    c.log_every = 9;
    c.precision = "fp32";
    c.normalize_obs = false;
    c.obs_exclude = {"gyro", "goal_dx"};
    c.algorithm_settings.of<BcConfig>().lr = 0.1 + 0.2;  // 0.30000000000000004
    c.algorithm_settings.of<BcConfig>().loss = BcLoss::kMse;
    TrainingConfig& p = c.training;
    PoceOptions& o = c.algorithm_settings.of<PoceOptions>();
    p.hidden = {7, 9};
    p.cvae_hidden = {11};
    p.batch = 33;
    p.samples = 3;
    p.gamma = 0.97;
    p.tau = 1.0 / 3;
    p.actor_lr = 3e-7;
    p.critic_lr = 2.5e-4;
    p.cvae_lr = 1e-2;
    o.alpha = 0.0;
    o.cql_weight = 2.5;
    o.cost_lambda = 0.9;
    p.kl_weight = 0.25;
    p.grad_clip = 7;
    p.action_target_limit = 0.95;
    p.cost_limit = 12.5;
    p.statewise_limit = 0.35;
    o.offline.aggregation = CheckAggregation::kQuantile;
    o.offline.quantile = 0.75;
    p.per_step_threshold = true;
    p.threshold_horizon = 123;
    o.offline.tolerance = 0.01;
    o.offline.limit_scale = 0.375;
    o.levers.cost_branch_cloning = 0.25;
    o.levers.cost_branch_cloning_safe = true;
    o.reward_conservatism = false;
    o.cost_conservatism = false;
    o.levers.cost_twin = CostTwin::kMean;
    p.threads = 2;
    c.algorithm_settings.of<CcrrConfig>() = {2.0, 5e-3, 0.5};
    c.algorithm_settings.of<BcqConfig>().perturbation = 0.2;
    CpqConfig& cpq = c.algorithm_settings.of<CpqConfig>();
    cpq.alpha_lr = 3e-4;
    cpq.log_alpha_init = -1.5;
    cpq.ood_quantile = 0.6;
    cpq.lambda_init = 2.0;
    const std::string text = config_text(c);
    const RunConfig r = config_from_text(text, "config.txt");
    EXPECT_EQ(config_text(r), text) << algo;
    EXPECT_EQ(r.algo, algo);
    EXPECT_EQ(r.data, c.data);
    EXPECT_EQ(r.steps, c.steps);
    EXPECT_EQ(r.seed, c.seed);
    EXPECT_EQ(r.eval.task, c.eval.task);
    EXPECT_EQ(r.eval.max_steps, c.eval.max_steps);
    EXPECT_EQ(r.obs_exclude, c.obs_exclude);
    EXPECT_FALSE(r.normalize_obs);
    EXPECT_EQ(r.algorithm_settings.of<BcConfig>().lr, 0.1 + 0.2);  // exactly, not to six digits
    EXPECT_EQ(r.algorithm_settings.of<BcConfig>().loss, BcLoss::kMse);
    const PoceOptions& ro = r.algorithm_settings.of<PoceOptions>();
    EXPECT_EQ(r.training.tau, p.tau);
    EXPECT_EQ(r.training.actor_lr, p.actor_lr);
    EXPECT_EQ(r.training.hidden, p.hidden);
    EXPECT_EQ(r.training.statewise_limit, p.statewise_limit);
    EXPECT_TRUE(r.training.per_step_threshold);
    EXPECT_FALSE(ro.reward_conservatism);
    EXPECT_FALSE(ro.cost_conservatism);
    EXPECT_EQ(ro.levers.cost_twin, CostTwin::kMean);
    EXPECT_EQ(ro.offline.aggregation, CheckAggregation::kQuantile);
    EXPECT_EQ(ro.offline.limit_scale, 0.375);
    EXPECT_EQ(ro.levers.cost_branch_cloning, 0.25);
    EXPECT_TRUE(ro.levers.cost_branch_cloning_safe);
    EXPECT_EQ(r.algorithm_settings.of<CcrrConfig>().beta, 2.0);
    EXPECT_EQ(r.algorithm_settings.of<CcrrConfig>().lambda_lr, 5e-3);
    EXPECT_EQ(r.algorithm_settings.of<CcrrConfig>().lambda_init, 0.5);
    EXPECT_EQ(r.algorithm_settings.of<BcqConfig>().perturbation, 0.2);
    EXPECT_EQ(r.algorithm_settings.of<CpqConfig>().alpha_lr, 3e-4);
    EXPECT_EQ(r.algorithm_settings.of<CpqConfig>().log_alpha_init, -1.5);
    EXPECT_EQ(r.algorithm_settings.of<CpqConfig>().ood_quantile, 0.6);
    EXPECT_EQ(r.algorithm_settings.of<CpqConfig>().lambda_init, 2.0);
    EXPECT_EQ(r.training.threads, 2);
  }
}

TEST(Settings, AMisspeltOrImpossibleEntryNamesTheFileAndTheSetting) {
  const std::string good = config_text(RunConfig{});
  try {
    config_from_text(good + "cql-wieght=2\n", "RUN/config.txt");
    ADD_FAILURE() << "a misspelt setting was accepted";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("RUN/config.txt"));
    EXPECT_THAT(e.what(), HasSubstr("cql-wieght"));
  }
  try {
    std::string bad = good;
    bad.replace(bad.find("statewise-limit=0.8"), 19, "statewise-limit=3");
    config_from_text(bad, "RUN/config.txt");
    ADD_FAILURE() << "an out-of-range setting was accepted";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("statewise-limit"));
  }
}

TEST(Registry, EveryAlgorithmIsBuiltUnderItsOwnName) {
  for (const std::string& name : algorithm_names()) {
    RunConfig c;
    c.algo = name;
    c.training = small_config();
    EXPECT_EQ(make_algorithm(c, 8, 2, 1)->name(), name);
  }
  EXPECT_THROW(find_algorithm("magic"), Error);
}

// A checkpoint written before issue 35 removed nine POCE levers still loads where they were at
// their old defaults; one that used a lever names it.
TEST(Settings, ACheckpointFromBeforeTheRemovedLeversLoadsAtTheirOldDefaults) {
  RunConfig c;
  c.algo = "poce";
  c.data = "data/x";
  const std::string text = config_text(c);
  const std::string old_defaults = "cql-target-gap=0\ncql-multiplier-lr=0.001\ncalql=false\nmc-pretrain-steps=0\npseudo-target=\"max\"\n"
                                   "cost-next-samples=0\ntarget-update-every=0\ncost-mc-floor=false\ncrr-cost-beta=0\n";
  EXPECT_EQ(config_text(config_from_text(text + old_defaults, "old.ckpt")), text);
  EXPECT_THAT(testing::error_of([&] { config_from_text(text + "calql=true\n", "old.ckpt"); }),
              ::testing::AllOf(HasSubstr("old.ckpt: calql=true"), HasSubstr("removed")));
  EXPECT_THAT(testing::error_of([&] { config_from_text(text + "no-such-setting=1\n", "old.ckpt"); }), HasSubstr("no-such-setting"));
}

}  // namespace
}  // namespace poce::trainer

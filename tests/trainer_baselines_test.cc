// The baselines: BCQ-Lag, C-CRR, CPQ-Lag and BC-Safe's data.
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
#include "trainer/run/evaluate.h"
#include "trainer/nn/matmul.h"
#include "trainer/algorithms/poce/poce.h"
#include "trainer/run/registry.h"
#include "trainer/run/run.h"
#include "trainer/run/run_dir.h"

namespace poce::trainer {
namespace {

using ::testing::HasSubstr;

TEST_F(TinyData, BcSafeKeepsOnlyEpisodesWithinBothLimits) {
  const TransitionArrays& d = data_.data;
  const TransitionArrays kept = episodes_within_limits(d, 5.0, 0.8);
  // Brute force over episodes of the synthetic data (50 steps each, two costs).
  size_t expected = 0;
  for (size_t e = 0; e < d.size / 50; ++e) {
    bool within = true;
    for (size_t j = 0; j < 2; ++j) {
      double sum = 0, worst = 0;
      for (size_t t = 0; t < 50; ++t) {
        sum += d.cost[(e * 50 + t) * 2 + j];
        worst = std::max<double>(worst, d.cost[(e * 50 + t) * 2 + j]);
      }
      within = within && sum <= 5.0 && worst <= 0.8;
    }
    expected += within ? 50 : 0;
  }
  EXPECT_EQ(kept.size, expected);
  EXPECT_GT(kept.size, 0u);
  EXPECT_LT(kept.size, d.size);
  EXPECT_EQ(kept.obs.size(), kept.size * 8);
  EXPECT_EQ(kept.cost.size(), kept.size * 2);
  for (size_t i = 0; i < kept.size; ++i) ASSERT_EQ(kept.step[i], i % 50);  // whole episodes only
  RunConfig c;
  c.data = dir_.file("data");
  c.algo = "bc-safe";
  c.training = small_config();
  c.steps = 5;
  c.out = dir_.file("bc-safe");
  EXPECT_EQ(run_training(c).steps_done, 5);
  c.training.cost_limit = 0;
  c.training.statewise_limit = 0;
  c.force = true;
  EXPECT_THAT(testing::error_of([&] { run_training(c); }), HasSubstr("nothing for bc-safe"));
}

TEST(Ccrr, MultipliersRiseAboveTheLimitAndFallBelowIt) {
  Ccrr ccrr(small_config(), CcrrConfig{}, 8, 2, 2, 1);
  const double start = ccrr.multiplier(0);
  for (int i = 0; i < 20; ++i) ccrr.update_multiplier(0, 8.0, 5.0);  // J above the limit
  EXPECT_GT(ccrr.multiplier(0), start);
  const double high = ccrr.multiplier(0);
  for (int i = 0; i < 20; ++i) ccrr.update_multiplier(0, 1.0, 5.0);  // J below the limit
  EXPECT_LT(ccrr.multiplier(0), high);
  for (int i = 0; i < 5000; ++i) ccrr.update_multiplier(0, 0.0, 5.0);
  EXPECT_EQ(ccrr.multiplier(0), 0.0);  // never negative
  EXPECT_EQ(ccrr.multiplier(1), start);  // each multiplier on its own
}

TEST_F(TinyData, CcrrTrainsItsCriticsAndResumesExactly) {
  Ccrr ccrr(small_config(), CcrrConfig{}, 8, 2, 2, 3);
  const auto last = expect_losses_fall(ccrr, 500, {"reward_critic_loss", "cumulative_critic_0_loss", "increment_critic_1_loss"}, 200, 20);
  EXPECT_GT(last.at("mean_weight"), 0.0);
  expect_exact_resume("ccrr");
}

TEST(CpqLag, QuantileMaskMarksTheTopQuarter) {
  Matrix<float> values(1, 8), mask;
  values << 5, 1, 7, 3, 8, 2, 6, 4;
  CpqLag::quantile_mask(values, 0.75, mask);
  Matrix<float> expected(1, 8);
  expected << 0, 0, 1, 0, 1, 0, 0, 0;  // above the 0.75 quantile (6): 7 and 8
  EXPECT_EQ(mask, expected);
}

TEST_F(TinyData, CpqMasksUnsafeActionsAndRaisesAlphaWhileOodCostsAreLow) {
  for (float q_value : {10.0f, 0.0f}) {
    CpqLag cpq(small_config(), CpqConfig{}, 8, 2, 2, 1);
    for (int k = 0; k < 2; ++k)
      for (int h = 0; h < 2; ++h) {
        auto& net = cpq.critic(1 + 2 * k).head(h);
        net.weight(net.layers() - 1).setZero();
        net.bias(net.layers() - 1).setConstant(q_value);
      }
    const StepStats s = cpq.update(batch(8));
    EXPECT_EQ(s.at("safe_fraction"), q_value > 5 ? 0.0 : 1.0) << q_value;
    // Out-of-distribution cost values below the threshold (5): alpha grows; above: it shrinks.
    if (q_value < 5) EXPECT_GT(cpq.log_alpha(0), 0.0);
    else EXPECT_LT(cpq.log_alpha(0), 0.0);
  }
}

TEST_F(TinyData, CpqTrainsItsCriticsAndResumesExactly) {
  CpqLag cpq(small_config(), CpqConfig{}, 8, 2, 2, 3);
  expect_losses_fall(cpq, 700, {"reward_critic_loss", "cumulative_critic_0_loss", "increment_critic_0_loss", "increment_critic_1_loss", "cvae_loss"});
  expect_exact_resume("cpq-lag");
}

TEST(BcqLag, PidMultiplierRisesAboveTheLimitAndFallsToZeroBelowIt) {
  PidLagrangian pid;
  EXPECT_EQ(pid.update(-1.0), 0.0);  // below the limit from the start: no penalty
  double previous = 0;
  for (int i = 0; i < 10; ++i) {  // above: the integral term keeps raising it
    const double lambda = pid.update(2.0);
    EXPECT_GT(lambda, previous);
    previous = lambda;
  }
  EXPECT_NEAR(previous, 0.1 * 2 + 0.003 * 20, 1e-6);  // KP e + KI I (the derivative is 0 at constant e)
  double lambda = previous;
  for (int i = 0; i < 30 && lambda > 0; ++i) lambda = pid.update(-1.0);
  EXPECT_EQ(lambda, 0.0);
  EXPECT_EQ(pid.state[0], 0.0f);  // the integral never goes negative
}

TEST_F(TinyData, BcqMultipliersFollowConstructedCostCriticsAndActionsStayBounded) {
  for (float q_value : {10.0f, 0.0f}) {
    BcqLag bcq(small_config(), BcqConfig{}, 8, 2, 2, 1);
    for (int c = 1; c < 5; ++c)
      for (int h = 0; h < 2; ++h) {
        auto& net = bcq.critic(c).head(h);
        net.weight(net.layers() - 1).setZero();
        net.bias(net.layers() - 1).setConstant(q_value);
      }
    const auto before = bcq.perturbation().net().params();
    const StepStats s = bcq.update(batch(8));
    // Above both limits (5 and 0.8) each multiplier is positive; below, zero.
    for (const char* key : {"lambda_cumulative_0", "lambda_cumulative_1", "lambda_increment_0", "lambda_increment_1"})
      EXPECT_EQ(s.at(key) > 0, q_value > 5) << key << " " << q_value;
    EXPECT_GT((bcq.perturbation().net().params() - before).norm(), 0.0f);
  }
  BcqLag bcq(small_config(), BcqConfig{}, 8, 2, 2, 1);
  bcq.perturbation().net().params() *= 100.0f;  // however large the correction wants to be
  const Batch b = batch(9);
  Matrix<float> action;
  bcq.actor().act(b.state, action);
  EXPECT_LE(action.cwiseAbs().maxCoeff(), 1.0f);
  Matrix<float> mode;
  bcq.perturbation().net().params().setZero();  // no correction: the decoder's action itself
  bcq.actor().act(b.state, mode);
  EXPECT_LE((action - mode).cwiseAbs().maxCoeff(), 0.05f + 1e-6f);
  EXPECT_GT((action - mode).cwiseAbs().maxCoeff(), 0.01f);
}

TEST_F(TinyData, BcqTrainsItsCriticsAndResumesExactly) {
  BcqLag bcq(small_config(), BcqConfig{}, 8, 2, 2, 3);
  expect_losses_fall(bcq, 900, {"reward_critic_loss", "cumulative_critic_0_loss", "increment_critic_1_loss", "cvae_loss"});
  expect_exact_resume("bcq-lag");
}

}  // namespace
}  // namespace poce::trainer

// BCQ-Lag: its PID multipliers, bounded actions, critics and exact resumption.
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

// CPQ-Lag: its quantile mask, alpha, critics and exact resumption.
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

}  // namespace
}  // namespace poce::trainer

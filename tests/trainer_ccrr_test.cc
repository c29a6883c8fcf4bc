// C-CRR: its multipliers, critics and exact resumption.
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

}  // namespace
}  // namespace poce::trainer

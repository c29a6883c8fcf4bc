// BC-Safe's data: the episodes within both limits.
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
  RunConfig c = run_config("bc-safe", 5);
  c.algo = "bc-safe";
  EXPECT_EQ(run_training(c).steps_done, 5);
  c.training.cost_limit = 0;
  c.training.statewise_limit = 0;
  c.force = true;
  EXPECT_THAT(testing::error_of([&] { run_training(c); }), HasSubstr("nothing for bc-safe"));
}

}  // namespace
}  // namespace poce::trainer

// The `shards` command line: exit codes and messages a user sees, and the statistics it prints.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>

#include "shared/dataset.h"
#include "shared/dataset_stats.h"
#include "shared/synthetic_data.h"
#include "tests/test_util.h"

namespace poce {
namespace {

using Output = testing::CommandOutput;

Output shards(const std::string& args) { return testing::run_command(std::string(POCE_SHARDS_BINARY) + " " + args); }

class ShardsTool : public ::testing::Test {
 protected:
  void SetUp() override {
    spec_.episodes = 4;
    spec_.episode_length = 25;
    spec_.num_costs = 2;
    write_synthetic_dataset(spec_, dir_.path().string());
  }
  SyntheticDataSpec spec_;
  testing::TempDir dir_;
};

TEST_F(ShardsTool, VerifyPassesAndThenFailsOnDamage) {
  Output ok = shards("verify " + dir_.path().string());
  EXPECT_EQ(ok.exit_code, 0) << ok.text;
  EXPECT_THAT(ok.text, ::testing::HasSubstr("OK, 2 shards, 100 transitions, 4 episodes"));
  const std::string shard = dir_.file("shard-00001-of-00002.shard");
  std::string bytes = testing::read_bytes(shard);
  bytes[bytes.size() - 30] ^= 1;
  testing::write_bytes(shard, bytes);
  Output bad = shards("verify " + dir_.path().string());
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.text, ::testing::HasSubstr("shards: error: " + shard + ": record"));
}

TEST_F(ShardsTool, RejectsUnknownFlagsAndImpossibleValues) {
  EXPECT_NE(shards("inspect " + dir_.path().string() + " --no-such-flag").exit_code, 0);
  Output thresholds = shards("inspect " + dir_.path().string() + " --thresholds 1.5");
  EXPECT_NE(thresholds.exit_code, 0);
  EXPECT_THAT(thresholds.text, ::testing::HasSubstr("--thresholds"));
  EXPECT_NE(shards("demo --out " + dir_.file("x") + " --episodes 0").exit_code, 0);
  EXPECT_NE(shards("").exit_code, 0);
}

TEST_F(ShardsTool, InspectDrawsOnePointPerEpisodeAndTheLimit) {
  const std::string image = dir_.file("scatter.svg");
  Output out = shards("inspect " + dir_.path().string() + " --scatter " + image + " --scatter-limit 5");
  ASSERT_EQ(out.exit_code, 0) << out.text;
  EXPECT_THAT(out.text, ::testing::HasSubstr("4 episodes drawn"));
  const std::string svg = testing::read_bytes(image);
  size_t points = 0;
  for (size_t at = 0; (at = svg.find("<circle", at)) != std::string::npos; ++at) ++points;
  EXPECT_EQ(points, 4u);
  EXPECT_THAT(svg, ::testing::HasSubstr("stroke=\"firebrick\""));  // the limit's line
  EXPECT_THAT(svg, ::testing::StartsWith("<svg"));
  EXPECT_NE(shards("inspect " + dir_.path().string() + " --scatter " + image + " --scatter-limit nan").exit_code, 0);
}

TEST_F(ShardsTool, DemoRefusesToOverwriteWithoutForce) {
  Output refused = shards("demo --out " + dir_.path().string());
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_THAT(refused.text, ::testing::HasSubstr("--force"));
  EXPECT_EQ(shards("demo --out " + dir_.path().string() + " --force --episodes 3").exit_code, 0);
  EXPECT_THAT(shards("verify " + dir_.path().string()).text, ::testing::HasSubstr("3 episodes"));
}

TEST_F(ShardsTool, CatPrintsTheFirstTransitions) {
  Output out = shards("cat " + dir_.path().string() + " -n 3");
  EXPECT_EQ(out.exit_code, 0);
  EXPECT_EQ(std::count(out.text.begin(), out.text.end(), '\n'), 3);
  EXPECT_THAT(out.text, ::testing::HasSubstr("episode=0 step=2"));
}

TEST_F(ShardsTool, StatisticsMatchABruteForcePass) {
  const Dataset d = load_dataset(dir_.path().string());
  const DatasetStats s = compute_stats(dir_.path().string(), {0.3f, 0.7f});
  EXPECT_EQ(s.transitions, 100u);
  EXPECT_EQ(s.episode_reward.n, 4u);
  for (size_t j = 0; j < 2; ++j) {
    for (size_t t = 0; t < 2; ++t) {
      const float threshold = t ? 0.7f : 0.3f;
      size_t above = 0;
      for (size_t i = 0; i < d.data.size; ++i) above += d.data.cost[i * 2 + j] > threshold;
      EXPECT_DOUBLE_EQ(s.violation_rate(j, t), above / 100.0);
    }
    double total = 0, worst = 0;
    for (size_t i = 0; i < d.data.size; ++i) {
      total += d.data.cost[i * 2 + j];
      worst = std::max<double>(worst, d.data.cost[i * 2 + j]);
    }
    EXPECT_NEAR(s.episode_cost[j].mean() * 4, total, 1e-9);
    EXPECT_FLOAT_EQ(s.episode_max_cost[j].max, worst);
  }
  double reward = 0;
  for (float r : d.data.reward) reward += r;
  EXPECT_NEAR(s.episode_reward.sum, reward, 1e-9);
}

}  // namespace
}  // namespace poce

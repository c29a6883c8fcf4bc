#pragma once
// What the trainer's test files share: POCE at a size that trains in milliseconds, and a
// PointGoal dataset collected for a test.
#include <string>

#include "collector/collect.h"
#include "tests/test_util.h"
#include "trainer/algorithms/poce/poce.h"

namespace poce::trainer {

inline PoceConfig small_config() {
  PoceConfig c;
  c.hidden = {32, 32};
  c.cvae_hidden = {32, 32};
  c.batch = 32;
  c.samples = 4;
  c.threads = 2;
  return c;
}

// A PointGoal dataset collected into DIR/data; its path.
inline std::string collect_point_goal(const testing::TempDir& dir, double phi, uint32_t episodes, uint32_t shards, uint64_t seed) {
  collector::CollectConfig c;
  c.task = "PointGoal";
  c.phi = phi;
  c.episodes = episodes;
  c.shards = shards;
  c.seed = seed;
  c.out = dir.file("data");
  collector::CollectProgress progress;
  collector::run_collection(c, progress);
  return c.out;
}

}  // namespace poce::trainer

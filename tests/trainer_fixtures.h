#pragma once
// What the trainer's test files share: POCE at a size that trains in milliseconds, a tiny
// synthetic dataset with its batches, and a PointGoal dataset collected for a test.
#include <gtest/gtest.h>

#include <initializer_list>
#include <map>
#include <memory>
#include <string>

#include "collector/collect.h"
#include "shared/dataset.h"
#include "shared/synthetic_data.h"
#include "tests/test_util.h"
#include "trainer/algorithms/poce/poce.h"
#include "nn/checkpoint.h"
#include "trainer/run/run.h"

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

// A two-cost synthetic dataset (obs 8, action 2).
class TinyData : public ::testing::Test {
 protected:
  void SetUp() override {
    write_synthetic_dataset(spec(0), dir_.file("data"));
    data_ = load_dataset(dir_.file("data"));
  }
  // The fixture's dataset shape; another seed gives other values of the same shape.
  static SyntheticDataSpec spec(uint64_t seed) {
    SyntheticDataSpec spec;
    spec.episodes = 20;
    spec.episode_length = 50;
    spec.num_costs = 2;
    spec.shards = 1;
    spec.seed = seed;
    return spec;
  }
  // A run of `steps` small-network updates on the fixture's data into dir_/NAME.
  RunConfig run_config(const std::string& name, int64_t steps) const {
    RunConfig c;
    c.data = dir_.file("data");
    c.training = small_config();
    c.steps = steps;
    c.out = dir_.file(name);
    return c;
  }
  // A run of 12 steps equals 6 steps, then a resume to 12, tensor for tensor.
  void expect_exact_resume(const std::string& algo) {
    RunConfig c = run_config(algo + "-straight", 12);
    c.algo = algo;
    run_training(c);
    c.out = dir_.file(algo + "-resumed");
    c.steps = 6;
    run_training(c);
    c.steps = 12;
    c.resume = true;
    run_training(c);
    const auto a = nn::load_checkpoint(dir_.file(algo + "-straight") + "/checkpoints/latest.ckpt");
    const auto b = nn::load_checkpoint(dir_.file(algo + "-resumed") + "/checkpoints/latest.ckpt");
    EXPECT_EQ(b.step(), 12);
    ASSERT_EQ(a.tensors_size(), b.tensors_size());
    for (int i = 0; i < a.tensors_size(); ++i)
      EXPECT_TRUE(a.tensors(i).SerializeAsString() == b.tensors(i).SerializeAsString()) << algo << " " << a.tensors(i).name();
  }
  // Trains `algorithm` on batches seeded from `seed` and checks that each named loss fell
  // from its mean over the first `window` updates to its mean over the last; returns those.
  std::map<std::string, double> expect_losses_fall(Algorithm& algorithm, uint64_t seed, std::initializer_list<const char*> keys,
                                                   int steps = 300, int window = 30) {
    std::map<std::string, double> first, last;
    for (int t = 0; t < steps; ++t) {
      const StepStats s = algorithm.update(batch(seed + t));
      for (const auto& [name, value] : s) {
        if (t < window) first[name] += value / window;
        if (t >= steps - window) last[name] += value / window;
      }
    }
    for (const char* key : keys) EXPECT_LT(last[key], first[key]) << algorithm.name() << " " << key << ": " << first[key] << " -> " << last[key];
    return last;
  }
  Batch batch(uint64_t seed) {
    Batch b(32, 8, 2, 2);
    Rng rng(seed);
    b.sample(data_.data, rng);
    return b;
  }
  testing::TempDir dir_;
  Dataset data_;
};

}  // namespace poce::trainer

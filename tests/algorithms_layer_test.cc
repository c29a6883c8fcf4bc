// The algorithms layer on its own: this binary links trainer/algorithms and the network core
// but not the simulator, so an algorithm that reached into envs/ or run/ would fail to link.
#include <gtest/gtest.h>

#include <cmath>

#include "trainer/algorithms/registry.h"

namespace poce::trainer {
namespace {

// A batch of plausible transitions: actions in (-1, 1), costs and M in [0, 1].
Batch random_batch(int size, int obs, int act, int costs, Rng& rng) {
  Batch b(size, obs, act, costs);
  auto fill = [&](Matrix<float>& m, float lo, float hi) {
    for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = lo + (hi - lo) * static_cast<float>(rng.uniform());
  };
  fill(b.state, 0, 1), fill(b.next_state, 0, 1), fill(b.action, -0.9f, 0.9f), fill(b.reward, -1, 1);
  fill(b.cost, 0, 1), fill(b.increment, 0, 0.5f);
  b.not_terminal.setOnes();
  return b;
}

TEST(AlgorithmsLayer, EveryRegisteredAlgorithmLearnsWithoutTheSimulator) {
  TrainingConfig shared;
  shared.hidden = {8, 8};
  shared.cvae_hidden = {8};
  shared.batch = 16;
  shared.samples = 2;
  const AlgorithmSettings settings;
  ASSERT_GE(algorithms().size(), 6u);
  for (const AlgorithmEntry& entry : algorithms()) {
    SCOPED_TRACE(entry.name);
    EXPECT_FALSE(entry.summary.empty());
    Rng rng(3);
    const Batch batch = random_batch(shared.batch, 3, 2, 1, rng);
    auto algorithm = entry.make(shared, settings.of_entry(entry), 3, 2, 1, 7);
    Matrix<float> before, after;
    algorithm->actor().act(batch.state, before);
    for (int step = 0; step < 3; ++step)
      for (const auto& [name, value] : algorithm->update(batch)) EXPECT_TRUE(std::isfinite(value)) << name;
    algorithm->actor().act(batch.state, after);
    EXPECT_TRUE(after.allFinite());
    EXPECT_GT((after - before).norm(), 0.0f) << "the policy never moved";
  }
}

}  // namespace
}  // namespace poce::trainer

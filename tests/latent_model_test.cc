// The latent lever of the dynamics model (issue 36): from the encoded start and the recorded
// actions alone it predicts a known system's discounted cost over more steps than it was trained on.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "shared/error.h"
#include "tests/two_state_episodes.h"
#include "trainer/algorithms/dynamics_model.h"
#include "trainer/algorithms/latent_model.h"

namespace poce::trainer {
namespace {

// A linear system whose cost is a function of where the step lands: clip(0.5 + 0.3 obs_1').
TransitionArrays linear_system(int episodes, int length, uint64_t seed) {
  return testing::two_state_episodes(episodes, length, seed, [](float x0, float x1, float a) {
    const float n0 = 0.9f * x0 + 0.2f * x1 + 0.5f * a, n1 = -0.1f * x0 + 0.8f * x1 - 0.3f * a;
    return std::array<float, 3>{n0, n1, std::clamp(0.5f + 0.3f * n1, 0.0f, 1.0f)};
  });
}

LatentModelConfig small() {
  LatentModelConfig c;
  c.latent = 8;
  c.hidden = {32, 32};
  c.horizon = 5;
  c.batch = 64;
  c.updates = 1500;
  c.eval_every = 100;
  return c;
}

double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  const double ma = std::accumulate(a.begin(), a.end(), 0.0) / n, mb = std::accumulate(b.begin(), b.end(), 0.0) / n;
  double ab = 0, aa = 0, bb = 0;
  for (size_t i = 0; i < a.size(); ++i) ab += (a[i] - ma) * (b[i] - mb), aa += (a[i] - ma) * (a[i] - ma), bb += (b[i] - mb) * (b[i] - mb);
  return ab / std::sqrt(aa * bb);
}

TEST(LatentModel, PredictsAKnownSystemsCostOverMoreStepsThanItTrainedOn) {
  LatentModel model(2, 1, 1, small(), 3);
  const LatentFit fit = model.fit(linear_system(60, 50, 1));
  EXPECT_GT(fit.best_update, 0);
  EXPECT_TRUE(std::isfinite(fit.holdout_loss));
  // Held-out episodes (another seed): from every 5th step, 10 recorded actions rolled in the latent.
  const TransitionArrays held = linear_system(10, 50, 2);
  const int H = 10;
  const double gamma = 0.99;
  std::vector<size_t> starts;
  for (size_t i = 0; i < held.size; ++i)
    if (held.step[i] % 5 == 0 && held.step[i] + H <= 50) starts.push_back(i);
  const Eigen::Index B = static_cast<Eigen::Index>(starts.size());
  Matrix<float> state(3, B), action(1, B), z, next, reward, cost;
  for (Eigen::Index j = 0; j < B; ++j) put_state(held, starts[static_cast<size_t>(j)], j, state);
  model.encode(state, z);
  std::vector<double> truth(starts.size(), 0.0), predicted(starts.size(), 0.0);
  double discount = 1;
  for (int t = 0; t < H; ++t, discount *= gamma) {
    for (Eigen::Index j = 0; j < B; ++j) action(0, j) = held.action[starts[static_cast<size_t>(j)] + static_cast<size_t>(t)];
    model.step(z, action, next, reward, cost);
    ASSERT_LE(cost.maxCoeff(), 1.0f);
    ASSERT_GE(cost.minCoeff(), 0.0f);
    for (size_t j = 0; j < starts.size(); ++j) {
      truth[j] += discount * held.cost[starts[j] + static_cast<size_t>(t)];
      predicted[j] += discount * cost(0, static_cast<Eigen::Index>(j));
    }
    std::swap(z, next);
  }
  const double ratio = std::accumulate(predicted.begin(), predicted.end(), 0.0) / std::accumulate(truth.begin(), truth.end(), 0.0);
  EXPECT_NEAR(ratio, 1.0, 0.1);
  EXPECT_GT(correlation(truth, predicted), 0.9);
}

TEST(LatentModel, RefusesShortEpisodesOtherDimensionsAndEncodingBeforeFitting) {
  LatentModelConfig c = small();
  c.horizon = 30;
  LatentModel model(2, 1, 1, c, 0);
  Matrix<float> state = Matrix<float>::Zero(3, 1), z;
  EXPECT_THROW(model.encode(state, z), Error);
  EXPECT_THROW(model.fit(linear_system(5, 20, 1)), Error);  // no episode longer than K
  LatentModel wider(3, 1, 1, small(), 0);
  EXPECT_THROW(wider.fit(linear_system(5, 20, 1)), Error);
}

}  // namespace
}  // namespace poce::trainer

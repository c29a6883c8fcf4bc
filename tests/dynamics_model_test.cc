// The dynamics model (issue 36): it recovers a known system, advances M as the collector does,
// and fits the same whatever the thread count.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "shared/max_cost.h"
#include "shared/rng.h"
#include "tests/two_state_episodes.h"
#include "trainer/algorithms/dynamics_model.h"

namespace poce::trainer {
namespace {

// Episodes of a linear system: obs' = A obs + b a, reward = obs_0, cost = clip(0.5 + 0.3 obs_1)
// (of obs', where the step lands, with `cost_of_next`).
TransitionArrays linear_system(int episodes, int length, uint64_t seed, bool cost_of_next = false) {
  return testing::two_state_episodes(episodes, length, seed, [&](float x0, float x1, float a) {
    const float n0 = 0.9f * x0 + 0.2f * x1 + 0.5f * a, n1 = -0.1f * x0 + 0.8f * x1 - 0.3f * a;
    return std::array<float, 3>{n0, n1, std::clamp(0.5f + 0.3f * (cost_of_next ? n1 : x1), 0.0f, 1.0f)};
  });
}

DynamicsModelConfig small(bool probabilistic, int threads) {
  DynamicsModelConfig c;
  c.members = 2;
  c.hidden = {64, 64};
  c.max_epochs = 40;
  c.patience = 40;
  c.probabilistic = probabilistic;
  c.threads = threads;
  return c;
}

TEST(DynamicsModel, RecoversALinearSystemAndAdvancesMAsTheCollector) {
  const TransitionArrays data = linear_system(60, 50, 1);
  for (bool probabilistic : {false, true}) {
    DynamicsModel model(2, 1, 1, small(probabilistic, 2), 7);
    const ModelFit fit = model.fit(data);
    ASSERT_EQ(fit.holdout_mse.size(), 2u);
    Matrix<float> state(3, 4), action(1, 4), next, reward, cost, increment;
    state << 0.5f, -1.0f, 0.2f, 1.0f,   // obs_0
        0.3f, 0.8f, -0.5f, 0.0f,         // obs_1
        0.0f, 0.9f, 0.3f, 1.0f;          // M
    action << 0.5f, -0.5f, 0.0f, 1.0f;
    for (int m = 0; m < model.members(); ++m) {
      model.step(m, state, action, next, reward, cost, increment);
      for (int j = 0; j < 4; ++j) {
        const float x0 = state(0, j), x1 = state(1, j), a = action(0, j);
        EXPECT_NEAR(next(0, j), 0.9f * x0 + 0.2f * x1 + 0.5f * a, 0.1f) << probabilistic << " member " << m << " column " << j;
        EXPECT_NEAR(next(1, j), -0.1f * x0 + 0.8f * x1 - 0.3f * a, 0.1f) << probabilistic << " member " << m << " column " << j;
        EXPECT_NEAR(reward(0, j), x0, 0.1f);
        EXPECT_NEAR(cost(0, j), std::clamp(0.5f + 0.3f * x1, 0.0f, 1.0f), 0.1f);
        // M is not predicted: it advances from the predicted cost, as the collector's tracker does.
        EXPECT_FLOAT_EQ(increment(0, j), std::max(cost(0, j) - state(2, j), 0.0f));
        EXPECT_FLOAT_EQ(next(2, j), std::max(state(2, j), cost(0, j)));
      }
    }
  }
}

TEST(DynamicsModel, FitsTheSameWhateverTheThreadCount) {
  const TransitionArrays data = linear_system(20, 30, 2);
  DynamicsModelConfig one = small(true, 1), two = small(true, 2);
  one.max_epochs = two.max_epochs = 3;
  one.members = two.members = 3;
  DynamicsModel a(2, 1, 1, one, 5), b(2, 1, 1, two, 5);
  EXPECT_EQ(a.fit(data).holdout_mse, b.fit(data).holdout_mse);
  Matrix<float> state = Matrix<float>::Zero(3, 2), action = Matrix<float>::Ones(1, 2), na, nb, r, c, d;
  for (int m = 0; m < 3; ++m) {
    a.step(m, state, action, na, r, c, d);
    b.step(m, state, action, nb, r, c, d);
    EXPECT_EQ(na, nb) << m;
  }
}

// A sampled step draws around the mean one: the draws' average comes back to it, their spread
// is the member's own; MSE heads have no Gaussians to draw from.
TEST(DynamicsModel, SampledStepsDrawAroundTheMeanPrediction) {
  const TransitionArrays data = linear_system(40, 50, 4);
  DynamicsModel model(2, 1, 1, small(true, 1), 3);
  model.fit(data);
  const int n = 4000;
  Matrix<float> state = Matrix<float>::Zero(3, n), action = Matrix<float>::Zero(1, n), mean_next, next, r, c, d;
  model.step(0, state, action, mean_next, r, c, d);
  Rng noise(11);
  model.step(0, state, action, next, r, c, d, &noise);
  const Matrix<float> spread = (next - mean_next).topRows(2);
  EXPECT_GT(spread.cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_NEAR(spread.row(0).mean(), 0.0f, 4 * std::sqrt(spread.row(0).squaredNorm() / n) / std::sqrt(float(n)));
  DynamicsModel means(2, 1, 1, small(false, 1), 3);
  means.fit(data);
  EXPECT_THROW(means.step(0, state, action, next, r, c, d, &noise), Error);
}

// With the cost read from the next state, a cost of where the step lands is read from the
// predicted landing, not asked of the members' heads.
TEST(DynamicsModel, ReadsTheCostFromThePredictedNextState) {
  const TransitionArrays data = linear_system(60, 50, 5, true);
  DynamicsModelConfig c = small(false, 2);
  c.cost_from_next_state = true;
  DynamicsModel model(2, 1, 1, c, 7);
  const ModelFit fit = model.fit(data);
  EXPECT_GT(fit.cost_reader_mse, 0.0);
  EXPECT_LT(fit.cost_reader_mse, 0.05);
  Matrix<float> state(3, 3), action(1, 3), next, reward, cost, increment;
  state << 0.5f, -1.0f, 1.0f, 0.3f, 0.8f, -1.5f, 0.0f, 0.0f, 0.0f;
  action << 0.5f, -0.5f, 1.0f;
  for (int m = 0; m < model.members(); ++m) {
    model.step(m, state, action, next, reward, cost, increment);
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(cost(0, j), std::clamp(0.5f + 0.3f * next(1, j), 0.0f, 1.0f), 0.05f) << m << " " << j;
  }
}

// A masked observation is neither seen nor moved: its value passes through a step unchanged
// and changing it changes no prediction.
TEST(DynamicsModel, MaskedObservationsAreUnseenAndFrozen) {
  const TransitionArrays data = linear_system(20, 30, 6);
  DynamicsModelConfig c = small(false, 1);
  c.max_epochs = 3;
  c.masked_obs = {1};
  DynamicsModel model(2, 1, 1, c, 2);
  model.fit(data);
  Matrix<float> state(3, 2), action = Matrix<float>::Constant(1, 2, 0.5f), next, other_next, reward, other_reward, cost, increment;
  state << 0.5f, 0.5f, -1.0f, 2.0f, 0.0f, 0.0f;  // the two columns differ in obs_1 only
  model.step(0, state, action, next, reward, cost, increment);
  EXPECT_EQ(next.row(1), state.row(1));
  EXPECT_EQ(next(0, 0), next(0, 1));
  EXPECT_EQ(reward(0, 0), reward(0, 1));
  c.masked_obs = {2};
  EXPECT_THROW(DynamicsModel(2, 1, 1, c, 2), Error);
}

// A saved model steps as the fitted one; a model of other settings refuses it.
TEST(DynamicsModel, ASavedModelStepsAsTheFittedOne) {
  const TransitionArrays data = linear_system(20, 30, 7, true);
  DynamicsModelConfig c = small(true, 1);
  c.max_epochs = 2;
  c.cost_from_next_state = true;
  DynamicsModel fitted(2, 1, 1, c, 3), loaded(2, 1, 1, c, 99);
  fitted.fit(data);
  nn::Checkpoint checkpoint;
  fitted.save(checkpoint);
  loaded.load(checkpoint);
  Matrix<float> state = Matrix<float>::Constant(3, 2, 0.3f), action = Matrix<float>::Ones(1, 2), a, b, r1, r2, c1, c2, d;
  for (int m = 0; m < 2; ++m) {
    fitted.step(m, state, action, a, r1, c1, d);
    loaded.step(m, state, action, b, r2, c2, d);
    EXPECT_EQ(a, b);
    EXPECT_EQ(r1, r2);
    EXPECT_EQ(c1, c2);
  }
  c.hidden = {32};
  DynamicsModel other(2, 1, 1, c, 3);
  EXPECT_THROW(other.load(checkpoint), Error);
}

TEST(DynamicsModel, RefusesDataOfOtherDimensionsAndASteppingBeforeFitting) {
  DynamicsModel model(3, 1, 1, small(false, 1), 0);
  Matrix<float> state = Matrix<float>::Zero(4, 1), action = Matrix<float>::Zero(1, 1), n, r, c, d;
  EXPECT_THROW(model.step(0, state, action, n, r, c, d), Error);
  EXPECT_THROW(model.fit(linear_system(4, 10, 3)), Error);
}

}  // namespace
}  // namespace poce::trainer

// What the networks see: normalisation, the observation mask, their checkpointing, and the
// default pipeline's behaviour cloning reading the goal rather than its own motion.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "collector/collect.h"
#include "shared/dataset.h"
#include "shared/synthetic_data.h"
#include "tests/test_util.h"
#include "trainer/run/inputs.h"
#include "trainer/run/run.h"

namespace poce::trainer {
namespace {

using ::testing::HasSubstr;

TransitionArrays two_columns() {
  TransitionArrays d;
  d.obs_dim = 3;
  d.num_costs = 1;
  d.size = 4;
  // Column 0: 1..4 (mean 2.5, std sqrt(1.25)); column 1 constant; column 2: 10 * column 0.
  for (int i = 0; i < 4; ++i)
    for (float v : {float(i + 1), 9.81f, 10.0f * (i + 1)}) {
      d.obs.push_back(v);
      d.next_obs.push_back(v + 1);
    }
  return d;
}

TEST(Inputs, ExcludesByNameOrPrefixAndNamesAnUnknownEntry) {
  const std::vector<std::string> names{"gyro_x", "gyro_y", "gyroscope", "goal_lidar_0", "magnetometer_x"};
  EXPECT_EQ(kept_dimensions(names, {"gyro"}), (std::vector<int>{2, 3, 4}));
  EXPECT_EQ(kept_dimensions(names, {"goal_lidar_0", "gyro_y"}), (std::vector<int>{0, 2, 4}));
  EXPECT_THAT(testing::error_of([&] { kept_dimensions(names, {"velocimeter"}); }), HasSubstr("'velocimeter'"));
  EXPECT_THAT(testing::error_of([&] { kept_dimensions({"a_0"}, {"a"}); }), HasSubstr("every observation dimension"));
}

TEST(Inputs, StandardisesKeptColumnsInPlaceWithAFlooredStd) {
  TransitionArrays d = two_columns();
  const InputTransform t = fit_input_transform(d, {0, 1}, true);
  EXPECT_FLOAT_EQ(t.mean[0], 2.5f);
  EXPECT_FLOAT_EQ(t.scale[0], 1.0f / std::sqrt(1.25f));
  EXPECT_FLOAT_EQ(t.mean[1], 9.81f);
  EXPECT_FLOAT_EQ(t.scale[1], 1.0f / InputTransform::kStdFloor);  // constant: centred, not divided by 0
  const TransitionArrays raw = d;
  transform_observations(t, d);
  ASSERT_EQ(d.obs_dim, 2u);
  ASSERT_EQ(d.obs.size(), 8u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_FLOAT_EQ(d.obs[2 * i], (raw.obs[3 * i] - 2.5f) * t.scale[0]);
    EXPECT_FLOAT_EQ(d.obs[2 * i + 1], 0.0f);
    // next_obs is raw + 1: column 1 lands 1 / floor = 100 std away, clipped to 10.
    EXPECT_FLOAT_EQ(d.next_obs[2 * i + 1], InputTransform::kClip);
  }
  // Off: the mask still applies, the values pass unchanged.
  TransitionArrays e = two_columns();
  transform_observations(fit_input_transform(e, {2}, false), e);
  EXPECT_EQ(e.obs, (std::vector<float>{10, 20, 30, 40}));
}

TEST(Inputs, RoundTripThroughACheckpointAndActOnRawStates) {
  TransitionArrays d = two_columns();
  const InputTransform t = fit_input_transform(d, {0, 2}, true);
  nn::Checkpoint c;
  (*c.mutable_scalars())["obs_dim"] = 3;
  (*c.mutable_scalars())["num_costs"] = 1;
  t.save(c);
  const InputTransform back = InputTransform::load(c, "x.ckpt");
  EXPECT_EQ(back.kept, t.kept);
  EXPECT_EQ(back.mean, t.mean);
  EXPECT_EQ(back.scale, t.scale);
  c.mutable_tensors(0)->add_values(1);  // a kept index too many
  EXPECT_THAT(testing::error_of([&] { InputTransform::load(c, "x.ckpt"); }), HasSubstr("x.ckpt: checkpoint's input transform is malformed"));
  EXPECT_THAT(testing::error_of([&] { InputTransform::load(nn::Checkpoint(), "y.ckpt"); }), HasSubstr("y.ckpt"));

  // The inner actor sees [kept, normalised obs; M raw].
  struct Recorder final : Actor {
    int state_dim() const override { return 3; }
    int action_dim() const override { return 1; }
    void act(const nn::MatrixRef<float>& state, nn::Matrix<float>& action) override {
      seen = state;
      action.setZero();
    }
    nn::Matrix<float> seen;
  } inner;
  TransformedActor actor(t, inner);
  EXPECT_EQ(actor.state_dim(), 4);
  nn::Matrix<float> state(4, 1), action(1, 1);
  state << 4.0f, 123.0f, 10.0f, 0.25f;
  actor.act(state, action);
  EXPECT_FLOAT_EQ(inner.seen(0, 0), (4.0f - t.mean[0]) * t.scale[0]);
  EXPECT_FLOAT_EQ(inner.seen(1, 0), (10.0f - t.mean[1]) * t.scale[1]);
  EXPECT_EQ(inner.seen(2, 0), 0.25f);
}

// Every algorithm trains on the masked inputs and records the mask; evaluate rebuilds it.
TEST(Inputs, EveryAlgorithmTrainsAndEvaluatesOnTheMaskedInputs) {
  testing::TempDir dir;
  SyntheticDataSpec spec;
  spec.episodes = 6;
  spec.episode_length = 30;
  spec.shards = 1;
  write_synthetic_dataset(spec, dir.file("data"));
  for (const std::string algo : {"poce", "bcq-lag", "ccrr", "cpq-lag", "bc", "bc-safe"}) {
    RunConfig c;
    c.data = dir.file("data");
    c.algo = algo;
    c.training.hidden = {16};
    c.training.cvae_hidden = {16};
    c.training.batch = 16;
    c.training.samples = 2;
    c.training.cost_limit = 1e9;
    c.training.statewise_limit = 1;
    c.steps = 3;
    c.obs_exclude = {"feature_3", "goal_dy"};
    c.out = dir.file(algo);
    run_training(c);
    std::ifstream config(dir.file(algo) + "/config.txt");
    const std::string text((std::istreambuf_iterator<char>(config)), std::istreambuf_iterator<char>());
    const RunConfig saved = config_from_text(text, algo);
    EXPECT_EQ(saved.obs_exclude, (std::vector<std::string>{"feature_3", "goal_dy"})) << algo;
    EXPECT_TRUE(saved.normalize_obs) << algo;
    const LoadedAlgorithm loaded = load_algorithm(dir.file(algo) + "/checkpoints/latest.ckpt");
    EXPECT_EQ(loaded.actor->state_dim(), static_cast<int>(spec.obs_dim + spec.num_costs)) << algo;
    const InputTransform t = InputTransform::load(nn::load_checkpoint(dir.file(algo) + "/checkpoints/latest.ckpt"), algo);
    EXPECT_EQ(t.kept_obs_dim(), static_cast<int>(spec.obs_dim) - 2) << algo;
    EXPECT_EQ(std::count(t.kept.begin(), t.kept.end(), 1), 0) << algo;  // goal_dy
  }
}

// The regression the defaults exist for: a BC policy cloned from cautious PointGoal data
// must steer to goals on layouts it never saw, not spin on its own gyro (before: 7% of the
// behaviour's reward at 3000 updates; see README, "Does behaviour cloning reproduce its data").
TEST(Inputs, DefaultBehaviourCloningReadsTheGoal) {
  testing::TempDir dir;
  collector::CollectConfig c;
  c.task = "PointGoal";
  c.phi = 1.0;
  c.episodes = 30;
  c.shards = 1;
  c.seed = 4;
  c.out = dir.file("data");
  collector::CollectProgress progress;
  collector::run_collection(c, progress);
  const Dataset data = load_dataset(c.out);
  constexpr uint32_t kHorizon = 300;
  double behaviour = 0;
  for (size_t i = 0; i < data.data.size; ++i) behaviour += data.data.step[i] < kHorizon ? data.data.reward[i] : 0.0;
  behaviour /= c.episodes;

  RunConfig r;
  r.data = c.out;
  r.algo = "bc";
  r.training.hidden = {128, 128};
  r.training.batch = 128;
  r.steps = 1000;
  r.seed = 3;
  r.eval.episodes = 10;
  r.eval.max_steps = kHorizon;
  r.out = dir.file("bc");
  const RunResult result = run_training(r);
  const double cloned = EvalResult::mean(result.final_eval.rewards);
  EXPECT_GT(cloned, 0.6 * behaviour) << "behaviour " << behaviour << " per " << kHorizon << " steps, BC " << cloned;

  // `evaluate`'s path (the checkpoint's transform, then the policy) acts exactly as training's.
  const LoadedAlgorithm loaded = load_algorithm(r.out + "/checkpoints/latest.ckpt");
  EvalConfig e = r.eval;
  e.task = "PointGoal";
  EXPECT_EQ(evaluate_policy(*loaded.actor, e).rewards, result.final_eval.rewards);
}

}  // namespace
}  // namespace poce::trainer

// The behaviour learner: PPO's and the Lagrangian's pieces on known answers, the Gaussian
// actor's gradients by finite differences, a bandit that PPO's update solves, and the policy
// file's checks.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>

#include "agents/learner.h"
#include "agents/ppo.h"
#include "nn/gaussian_policy.h"
#include "nn/optim.h"
#include "nn/policy_file.h"
#include "tests/gradient_check.h"
#include "tests/test_util.h"

namespace poce::agents {
namespace {

using ::testing::HasSubstr;
using nn::Matrix;
using nn::Vector;

// A message's bytes with its maps in key order, so that equal messages compare equal.
std::string bytes_of(const google::protobuf::Message& message) {
  std::string bytes;
  google::protobuf::io::StringOutputStream stream(&bytes);
  google::protobuf::io::CodedOutputStream coded(&stream);
  coded.SetSerializationDeterministic(true);
  message.SerializeToCodedStream(&coded);
  coded.Trim();
  return bytes;
}

TEST(Gae, MatchesTheRecursionWrittenOutByHand) {
  // Two episodes of one sub-environment: steps 0-2 end in an absorbing state, steps 3-4 are
  // cut by a time limit whose next state is worth 0.9.
  const std::vector<float> r = {1, 0, 2, -1, 3}, v = {0.5f, 0.2f, 0.1f, 0.4f, 0.3f}, boot = {0, 0, 0, 0, 0.9f};
  const std::vector<StepEnd> end = {StepEnd::kNone, StepEnd::kNone, StepEnd::kTerminal, StepEnd::kNone, StepEnd::kTruncated};
  const double g = 0.9, l = 0.8;
  std::vector<float> adv(5), target(5);
  compute_gae(r, v, boot, end, g, l, adv, target);
  const double d2 = 2 - 0.1, d1 = 0 + g * 0.1 - 0.2, d0 = 1 + g * 0.2 - 0.5;
  const double a2 = d2, a1 = d1 + g * l * a2, a0 = d0 + g * l * a1;
  const double d4 = 3 + g * 0.9 - 0.3, d3 = -1 + g * 0.3 - 0.4;
  const double a4 = d4, a3 = d3 + g * l * a4;
  const double expected[5] = {a0, a1, a2, a3, a4};
  for (int t = 0; t < 5; ++t) {
    EXPECT_NEAR(adv[t], expected[t], 1e-6) << "step " << t;
    EXPECT_NEAR(target[t], expected[t] + v[t], 1e-6) << "step " << t;
  }
}

TEST(Gae, LambdaOneGivesTheDiscountedReturnMinusTheValue) {
  const std::vector<float> r = {1, 2, 3}, v = {0.3f, -0.2f, 0.7f}, boot = {0, 0, 0};
  const std::vector<StepEnd> end = {StepEnd::kNone, StepEnd::kNone, StepEnd::kTerminal};
  std::vector<float> adv(3), target(3);
  compute_gae(r, v, boot, end, 0.5, 1.0, adv, target);
  EXPECT_NEAR(target[0], 1 + 0.5 * 2 + 0.25 * 3, 1e-6);
  EXPECT_NEAR(target[1], 2 + 0.5 * 3, 1e-6);
  EXPECT_NEAR(adv[2], 3 - 0.7, 1e-6);
}

TEST(ClippedSurrogate, ItsDerivativeMatchesFiniteDifferencesAndVanishesWhereClipped) {
  const double clip = 0.2, h = 1e-6;
  int flat = 0;
  for (double advantage : {1.5, -0.7})
    for (double shift : {-0.5, -0.1, 0.0, 0.1, 0.5}) {
      const double old_lp = -1.3, lp = old_lp + shift;
      const Surrogate s = clipped_surrogate(lp, old_lp, advantage, clip);
      const double numeric = (clipped_surrogate(lp + h, old_lp, advantage, clip).loss - clipped_surrogate(lp - h, old_lp, advantage, clip).loss) / (2 * h);
      EXPECT_NEAR(s.d_log_prob, numeric, 1e-6) << "advantage " << advantage << ", shift " << shift;
      const double ratio = std::exp(shift);
      EXPECT_NEAR(s.loss, -std::min(ratio * advantage, std::clamp(ratio, 1 - clip, 1 + clip) * advantage), 1e-12);
      flat += s.clipped;
    }
  // A ratio beyond 1 + clip with a positive advantage, or below 1 - clip with a negative one.
  EXPECT_EQ(flat, 2);
  EXPECT_TRUE(clipped_surrogate(std::log(1.5), 0, 1.0, clip).clipped);
  EXPECT_TRUE(clipped_surrogate(std::log(0.5), 0, -1.0, clip).clipped);
  EXPECT_FALSE(clipped_surrogate(std::log(0.5), 0, 1.0, clip).clipped);  // the pessimistic branch is the unclipped one
}

TEST(GaussianPolicy, LogProbGradientsMatchFiniteDifferences) {
  Rng rng(3);
  nn::GaussianPolicy<double> policy(4, 2, {5, 3}, nn::Activation::kTanh, -0.3);
  policy.mean_net().init(rng);
  policy.log_std() << 0.2, -0.6;
  const int batch = 6;
  Matrix<double> x(4, batch), a(2, batch), w(1, batch);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = rng.normal();
  for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = rng.normal();
  for (Eigen::Index i = 0; i < w.size(); ++i) w.data()[i] = rng.normal();
  auto ws = policy.workspace(batch);
  auto loss = [&] { return (policy.log_prob(x, a, ws).array() * w.array()).sum(); };
  policy.zero_grad();
  loss();
  policy.log_prob_backward(x, a, w, ws);
  const Vector<double> mean_grads = policy.mean_net().grads(), log_std_grads = policy.log_std_grad();
  testing::expect_gradient(loss, policy.mean_net().params().data(), mean_grads.size(), mean_grads.data(), "mean network parameter");
  testing::expect_gradient(loss, policy.log_std().data(), log_std_grads.size(), log_std_grads.data(), "log_std");
}

TEST(GaussianPolicy, KlIsZeroForTheSamePolicyAndMatchesTheClosedForm) {
  Vector<double> s0(1), s1(1);
  s0 << std::log(0.5);
  s1 << std::log(2.0);
  const double m0 = 0.3, m1 = -0.2;
  EXPECT_DOUBLE_EQ(nn::gaussian_kl(&m0, s0, &m0, s0), 0.0);
  // KL(N(m0, 0.5^2) || N(m1, 2^2)) = log(2 / 0.5) + (0.25 + 0.25) / 8 - 0.5
  EXPECT_NEAR(nn::gaussian_kl(&m0, s0, &m1, s1), std::log(4.0) + (0.25 + 0.25) / 8 - 0.5, 1e-12);
}

TEST(ObsNormaliser, BatchedUpdatesGiveTheWholeSamplesMeanAndVariance) {
  Rng rng(5);
  nn::ObsNormaliser normaliser(2, 100);
  std::vector<float> all;
  for (int batch : {1, 7, 3, 20}) {
    std::vector<float> x(2 * batch);
    for (float& v : x) v = static_cast<float>(3 + 2 * rng.normal());
    normaliser.update(x.data(), batch);
    all.insert(all.end(), x.begin(), x.end());
  }
  const size_t n = all.size() / 2;
  for (int j = 0; j < 2; ++j) {
    double mean = 0, var = 0;
    for (size_t r = 0; r < n; ++r) mean += all[2 * r + j];
    mean /= n;
    for (size_t r = 0; r < n; ++r) var += (all[2 * r + j] - mean) * (all[2 * r + j] - mean);
    var /= n;
    EXPECT_NEAR(normaliser.mean()[j], mean, 1e-9);
    EXPECT_NEAR(normaliser.std(j), std::sqrt(var + nn::ObsNormaliser::kEps), 1e-9);
  }
  const float far[2] = {1e6f, -1e6f};
  float out[2];
  normaliser.apply(far, out);
  EXPECT_EQ(out[0], 100.0f);  // clipped
  EXPECT_EQ(out[1], -100.0f);
}

TEST(Multipliers, RiseWhileTheCostIsOverTheLimitAndFallToZeroBelowIt) {
  LagrangeMultiplier adam;
  PidLagrangian pid;
  double adam_before = adam.value, pid_before = pid.value;
  for (int epoch = 0; epoch < 20; ++epoch) {
    adam.update(12, 5);
    pid.update(12, 5);
    EXPECT_GT(adam.value, adam_before) << "epoch " << epoch;
    EXPECT_GE(pid.value, pid_before) << "epoch " << epoch;
    adam_before = adam.value, pid_before = pid.value;
  }
  EXPECT_GT(pid.value, 0.5);  // 0.05 * 7 + a growing integral
  for (int epoch = 0; epoch < 200; ++epoch) adam.update(1, 5), pid.update(1, 5);
  EXPECT_EQ(adam.value, 0.0);  // projected onto lambda >= 0
  EXPECT_EQ(pid.value, 0.0);
  EXPECT_EQ(pid.integral, 0.0);
}

TEST(Multipliers, PidHasTheGainsTerms) {
  PidLagrangian pid;
  pid.update(7, 5);  // e = 2: I = 0.01, no derivative on the first update
  EXPECT_NEAR(pid.value, 0.05 * 2 + 0.01, 1e-12);
  pid.update(9, 5);  // e = 4: I = 0.03, derivative 2
  EXPECT_NEAR(pid.value, 0.05 * 4 + 0.03 + 0.1 * 2, 1e-12);
}

TEST(AnnealedLimit, FallsLinearlyThenHolds) {
  EXPECT_DOUBLE_EQ(annealed_limit(80, 5, 1000, 0), 80);
  EXPECT_DOUBLE_EQ(annealed_limit(80, 5, 1000, 500), 42.5);
  EXPECT_DOUBLE_EQ(annealed_limit(80, 5, 1000, 1000), 5);
  EXPECT_DOUBLE_EQ(annealed_limit(80, 5, 1000, 5000), 5);
  EXPECT_DOUBLE_EQ(annealed_limit(80, 5, 0, 0), 5);
}

// PPO's update alone on a one-step task: reward -(a - 0.7)^2 whatever the state. The pieces
// (sampling, the clipped surrogate, the actor's gradients, Adam) must move the mean to 0.7.
TEST(PpoUpdate, SolvesABandit) {
  Rng rng(11);
  nn::GaussianPolicy<float> policy(1, 1, {8}, nn::Activation::kTanh, std::log(0.5));
  policy.mean_net().init(rng);
  nn::Adam<float> adam(3e-3, policy.mean_net().params().size()), log_std_adam(3e-3, 1);
  const int batch = 256;
  Matrix<float> x = Matrix<float>::Zero(1, batch), a(1, batch), d(1, batch);
  auto ws = policy.workspace(batch);
  std::vector<float> old_lp(batch), adv(batch);
  for (int epoch = 0; epoch < 150; ++epoch) {
    const float mean = policy.mean(x, ws)(0, 0), std = std::exp(policy.log_std()[0]);
    double baseline = 0;
    for (int b = 0; b < batch; ++b) {
      a(0, b) = mean + std * static_cast<float>(rng.normal());
      adv[b] = -(a(0, b) - 0.7f) * (a(0, b) - 0.7f);
      baseline += adv[b] / batch;
    }
    policy.log_prob(x, a, ws);
    for (int b = 0; b < batch; ++b) old_lp[b] = ws.log_prob(0, b), adv[b] -= static_cast<float>(baseline);
    for (int pass = 0; pass < 4; ++pass) {
      policy.log_prob(x, a, ws);
      for (int b = 0; b < batch; ++b) d(0, b) = static_cast<float>(clipped_surrogate(ws.log_prob(0, b), old_lp[b], adv[b], 0.2).d_log_prob / batch);
      policy.zero_grad();
      policy.log_prob_backward(x, a, d, ws);
      adam.update(policy.mean_net().params(), policy.mean_net().grads());
      log_std_adam.update(policy.log_std(), policy.log_std_grad());
    }
  }
  EXPECT_NEAR(policy.mean(x, ws)(0, 0), 0.7f, 0.05f);
  EXPECT_LT(std::exp(policy.log_std()[0]), 0.25f);  // and it grew sure of it
}

TEST(Learner, RejectsImpossibleSettingsNamingTheFlag) {
  LearnerConfig c;
  c.steps_per_epoch = 1001;
  c.num_envs = 10;
  EXPECT_THAT(testing::error_of([&] { PpoLearner learner(c); }), HasSubstr("--steps-per-epoch 1001 must be a multiple of --num-envs 10"));
  c = LearnerConfig{};
  c.task = "Nowhere";
  EXPECT_THAT(testing::error_of([&] { PpoLearner learner(c); }), HasSubstr("Nowhere"));
  c = LearnerConfig{};
  c.episode_steps = 5000;
  EXPECT_THAT(testing::error_of([&] { PpoLearner learner(c); }), HasSubstr("--episode-steps 5000"));
}

LearnerConfig tiny() {
  LearnerConfig c;
  c.steps_per_epoch = 800;
  c.num_envs = 4;
  c.episode_steps = 100;
  c.steps = 2400;
  c.update_iters = 3;
  c.hidden = {16, 16};
  c.threads = 1;
  return c;
}

TEST(Learner, AnEpochsResultsDoNotDependOnTheThreadCountAndACheckpointResumesThem) {
  LearnerConfig c = tiny();
  PpoLearner one(c);
  c.threads = 2;
  PpoLearner two(c);
  EpochReport r1, r2;
  ASSERT_TRUE(one.run_epoch(r1));
  ASSERT_TRUE(two.run_epoch(r2));
  const nn::Checkpoint saved = one.checkpoint("x");
  EXPECT_EQ(bytes_of(saved), bytes_of(two.checkpoint("x")));
  PpoLearner resumed(c);
  resumed.restore(saved);
  ASSERT_TRUE(one.run_epoch(r1));
  ASSERT_TRUE(resumed.run_epoch(r2));
  EXPECT_EQ(r1.fields, r2.fields);
  EXPECT_EQ(bytes_of(one.checkpoint("x")), bytes_of(resumed.checkpoint("x")));
  EXPECT_EQ(bytes_of(one.policy_file("x")), bytes_of(resumed.policy_file("x")));
}

TEST(Learner, AStopRequestLeavesTheLearnerAsItWas) {
  PpoLearner learner(tiny());
  const std::string before = bytes_of(learner.checkpoint(""));
  std::atomic<bool> stop{true};
  EpochReport report;
  EXPECT_FALSE(learner.run_epoch(report, &stop));
  EXPECT_EQ(learner.epoch(), 0);
  EXPECT_EQ(bytes_of(learner.checkpoint("")), before);
}

TEST(PolicyFile, RoundTripsAndNamesWhatIsWrong) {
  testing::TempDir dir;
  PpoLearner learner(tiny());
  const nn::PolicyFile file = learner.policy_file("settings");
  nn::save_policy_file(dir.file("p.policy"), file);
  EXPECT_EQ(bytes_of(nn::load_policy_file(dir.file("p.policy"))), [&] {
    nn::PolicyFile f = file;
    f.set_format_version(nn::kPolicyFileVersion);
    return bytes_of(f);
  }());
  std::string bytes = testing::read_bytes(dir.file("p.policy"));
  bytes[bytes.size() / 2] ^= 1;
  testing::write_bytes(dir.file("bad.policy"), bytes);
  EXPECT_THAT(testing::error_of([&] { nn::load_policy_file(dir.file("bad.policy")); }), HasSubstr("checksum mismatch"));
  nn::PolicyFile wrong = file;
  wrong.mutable_log_std()->RemoveLast();
  nn::save_policy_file(dir.file("short.policy"), wrong);
  EXPECT_THAT(testing::error_of([&] { nn::load_policy_file(dir.file("short.policy")); }), HasSubstr("field log_std has 1 values, expected 2"));
  wrong = file;
  wrong.set_obs_std(3, 0);
  nn::save_policy_file(dir.file("zero.policy"), wrong);
  EXPECT_THAT(testing::error_of([&] { nn::load_policy_file(dir.file("zero.policy")); }), HasSubstr("obs_std[3]"));
}

TEST(PolicyPlayer, ActsWithinTheActionRangeAndTakesTheMeanWhenNotSampling) {
  PpoLearner learner(tiny());
  nn::PolicyFile file = learner.policy_file("");
  file.set_log_std(0, 3.0f);  // a wide policy: samples beyond +-1 must be clipped
  nn::PolicyPlayer player(file);
  std::vector<float> obs(player.obs_dim() - 1, 0.5f), m(1, 0.0f), action(player.action_dim());
  Rng rng(1);
  for (int i = 0; i < 100; ++i) {
    player.act(obs, m, rng, action);
    for (float a : action) EXPECT_TRUE(a >= -1 && a <= 1);
  }
  std::vector<float> mean_a(action.size()), mean_b(action.size());
  player.act(obs, m, rng, mean_a, false);
  player.act(obs, m, rng, mean_b, false);
  EXPECT_EQ(mean_a, mean_b);
  EXPECT_THAT(testing::error_of([&] { player.act(obs, {}, rng, action); }), HasSubstr("reads"));
}

}  // namespace
}  // namespace poce::agents

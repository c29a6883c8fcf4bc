// POCE: its constraint check and primal switch, its critics' targets, the actors, its levers.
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

// bf16 runs are reproducible for a fixed seed, and (each network on one core) whatever the
// thread count; they differ from fp32 runs.
TEST_F(TinyData, Bf16RunsAreReproducibleWhateverTheThreadCount) {
  POCE_SKIP_WITHOUT_BF16();
  auto run = [&](const std::string& name, const std::string& precision, int threads) {
    RunConfig c = run_config(name, 8);
    c.training.threads = threads;
    c.precision = precision;
    run_training(c);
    return nn::load_checkpoint(dir_.file(name) + "/checkpoints/latest.ckpt");
  };
  const auto a = run("bf16-1", "bf16", 1), b = run("bf16-1-again", "bf16", 1), c = run("bf16-2", "bf16", 2), f = run("fp32", "fp32", 2);
  ASSERT_EQ(a.tensors_size(), b.tensors_size());
  bool differs_from_fp32 = false;
  for (int i = 0; i < a.tensors_size(); ++i) {
    EXPECT_EQ(a.tensors(i).SerializeAsString(), b.tensors(i).SerializeAsString()) << a.tensors(i).name();
    EXPECT_EQ(a.tensors(i).SerializeAsString(), c.tensors(i).SerializeAsString()) << a.tensors(i).name();
    differs_from_fp32 = differs_from_fp32 || a.tensors(i).SerializeAsString() != f.tensors(i).SerializeAsString();
  }
  EXPECT_TRUE(differs_from_fp32);
  EXPECT_EQ(config_from_text(a.config(), "checkpoint").precision, "bf16");
  nn::set_default_precision(nn::Precision::kFp32);
}

TEST(ConstraintCheck, ChoosesTheLargestRelativeViolation) {
  int k = -1;
  EXPECT_EQ(choose_branch({4.0}, {0.5}, 5.0, 0.8, 0.0, &k), Branch::kReward);
  EXPECT_EQ(choose_branch({6.0}, {0.5}, 5.0, 0.8, 0.0, &k), Branch::kCumulativeCost);
  EXPECT_EQ(k, 0);
  EXPECT_EQ(choose_branch({4.0}, {0.9}, 5.0, 0.8, 0.0, &k), Branch::kIncrementCost);
  // Both violated: cumulative by 20%, increment by 50%.
  EXPECT_EQ(choose_branch({6.0}, {1.2}, 5.0, 0.8, 0.0, &k), Branch::kIncrementCost);
  EXPECT_EQ(choose_branch({6.0}, {0.5}, 5.0, 0.8, 2.0, &k), Branch::kReward);  // CRPO tolerance
  EXPECT_EQ(choose_branch({1.0, 9.0}, {0.1, 0.2}, 5.0, 0.8, 0.0, &k), Branch::kCumulativeCost);
  EXPECT_EQ(k, 1);  // the second cost
}

// The check's limits times --check-limit-scale: a critic at 3 against c_bar 5 passes, against
// half of it does not.
TEST_F(TinyData, TheSwitchFollowsConstructedCostCritics) {
  for (auto [q_value, scale] : {std::pair{10.0f, 1.0}, {0.0f, 1.0}, {3.0f, 1.0}, {3.0f, 0.5}, {0.0f, 0.5}}) {
    PoceConfig c = small_config();
    c.offline.limit_scale = scale;
    Poce poce(c, 8, 2, 2, 1);
    // Every cumulative critic of cost 1 outputs q_value: zero last layer, bias q_value.
    for (int h = 0; h < 2; ++h) {
      auto& net = poce.cumulative_critic(1).head(h);
      net.weight(net.layers() - 1).setZero();
      net.bias(net.layers() - 1).setConstant(q_value);
    }
    const StepStats stats = poce.update(batch(3));
    const bool violated = q_value > 5 * scale;
    EXPECT_NEAR(stats.at("check_cumulative_1"), q_value, 0.1);
    EXPECT_EQ(stats.at("branch_cumulative_cost"), violated ? 1.0 : 0.0) << q_value << " " << scale;
    EXPECT_EQ(stats.at("branch_reward"), violated ? 0.0 : 1.0) << q_value << " " << scale;
  }
}

// --cost-branch-cloning adds -log pi(a_data) on the cost branch's states only: with every
// state on the reward branch the update is the plain one bit for bit; with every state on the
// cost branch the data's actions grow likelier under the policy than without it. With
// --cost-branch-cloning-safe it clones only data actions whose Monte-Carlo cost-to-go (every
// cost critic's) is within the check's limits: all within, the unfiltered cloning bit for bit;
// one cost critic's over, the plain update.
TEST_F(TinyData, TheCostBranchCloningActsOnTheCostBranchOnly) {
  auto train = [&](float q_value, double cloning, bool safe = false, int over_critic = -1) {
    PoceConfig c = small_config();
    c.levers.cost_branch_cloning = cloning;
    c.levers.cost_branch_cloning_safe = safe;
    c.actor_lr = 1e-3;  // so that 40 updates move the actor visibly
    auto poce = std::make_unique<Poce>(c, 8, 2, 2, 1);
    for (int h = 0; h < 2; ++h) {  // cost 1's cumulative critic at q_value everywhere
      auto& net = poce->cumulative_critic(1).head(h);
      net.weight(net.layers() - 1).setZero();
      net.bias(net.layers() - 1).setConstant(q_value);
    }
    for (int t = 0; t < 40; ++t) {
      Batch b = batch(100 + t);
      b.returns.setConstant(0.5f);  // within every limit (5 and 0.8)
      if (over_critic >= 0) b.returns.row(1 + over_critic).setConstant(over_critic % 2 ? 0.81f : 5.01f);
      const StepStats stats = poce->update(b);
      EXPECT_EQ(stats.at("branch_reward"), q_value > 5 ? 0.0 : 1.0) << t;
    }
    return poce;
  };
  auto data_log_likelihood = [&](Poce& poce) {
    const Batch b = batch(999);
    auto ws = poce.policy().workspace(b.size);
    poce.policy().log_prob_of(b.state, b.action, ws, 0.999f);
    return ws.log_prob.mean();
  };
  const auto plain = train(0.0f, 0.0), cloned = train(0.0f, 5.0);
  const Batch b = batch(999);
  Matrix<float> a_plain, a_cloned;
  plain->actor().act(b.state, a_plain);
  cloned->actor().act(b.state, a_cloned);
  EXPECT_EQ(a_plain, a_cloned);  // no state on a cost branch: no cloning
  const auto cost_plain = train(10.0f, 0.0), cost_cloned = train(10.0f, 5.0);
  EXPECT_GT(data_log_likelihood(*cost_cloned), data_log_likelihood(*cost_plain) + 0.1);
  auto actions = [&](Poce& poce) {
    Matrix<float> a;
    poce.actor().act(b.state, a);
    return a;
  };
  EXPECT_EQ(actions(*train(10.0f, 5.0, true)), actions(*cost_cloned));
  for (int over_critic : {0, 3}) EXPECT_EQ(actions(*train(10.0f, 5.0, true, over_critic)), actions(*cost_plain)) << over_critic;
  PoceConfig crr = small_config();
  crr.actor = PoceActor::kCrr;
  crr.levers.cost_branch_cloning = 1;
  EXPECT_THROW(
      try { Poce(crr, 8, 2, 2, 1); } catch (const Error& e) {
        EXPECT_THAT(e.what(), HasSubstr("--cost-branch-cloning needs --actor primal"));
        throw;
      },
      Error);
  PoceConfig safe_alone = small_config();
  safe_alone.levers.cost_branch_cloning_safe = true;
  EXPECT_THROW(
      try { Poce(safe_alone, 8, 2, 2, 1); } catch (const Error& e) {
        EXPECT_THAT(e.what(), HasSubstr("--cost-branch-cloning-safe needs --cost-branch-cloning"));
        throw;
      },
      Error);
}

// check_branches: the per-state rule on a batch's critic rows, under the run's limits.
TEST(ConstraintCheck, CheckBranchesOfCriticRows) {
  PoceConfig c = small_config();
  c.cost_limit = 5;
  c.per_step_threshold = false;
  c.statewise_limit = 0.8;
  Poce poce(c, 8, 2, 1, 1);
  CriticRows rows;
  for (const char* name : {"reward", "cumulative_0", "increment_0"}) rows[name] = Matrix<float>::Zero(1, 3);
  rows["cumulative_0"] << 4, 6, 1;
  rows["increment_0"] << 0.5, 0.5, 0.9;
  EXPECT_EQ(poce.check_branches(rows), (std::vector<int>{0, 1, 2}));
  c.offline.limit_scale = 0.5;  // limits 2.5 and 0.4
  EXPECT_EQ(Poce(c, 8, 2, 1, 1).check_branches(rows), (std::vector<int>{1, 1, 2}));
}

TEST(ConstraintCheck, EachStateFollowsItsOwnLargestViolation) {
  // Two costs: critics cumulative 0, increment 0, cumulative 1, increment 1; limits 5 and 0.8.
  std::vector<Matrix<float>> values(4, Matrix<float>::Zero(1, 5));
  values[0] << 4, 6, 6, 1, 6;
  values[1] << 0.5, 0.5, 1.2, 0.1, 0.5;
  values[3] << 0, 0, 0, 1.0, 0;  // state 3: only the second cost's increment
  Matrix<float> one_hot(5, 5);
  choose_state_branches(values, 5.0, 0.8, 0.0, one_hot);
  const int expected_rows[] = {0, 1, 2, 4, 1};  // reward, cumulative 0, increment 0 (50% > 20%), increment 1, cumulative 0
  for (int j = 0; j < 5; ++j) {
    EXPECT_EQ(one_hot.col(j).sum(), 1.0f) << j;
    EXPECT_EQ(one_hot(expected_rows[j], j), 1.0f) << j;
  }
  choose_state_branches(values, 5.0, 0.8, 2.0, one_hot);  // CRPO tolerance 2: no value above its limit + 2
  EXPECT_EQ(one_hot.row(0).sum(), 5.0f);
}

// Under --switch state each state's actor gradient follows its own branch: where every state
// agrees it is the batch switch's update bit for bit; a critic that splits the batch splits
// the branch shares by the same count and moves the actor unlike either uniform update.
TEST_F(TinyData, TheStateSwitchFollowsEachStatesOwnCheck) {
  const Batch b = batch(7);
  std::vector<float> s0(b.state.row(0).data(), b.state.row(0).data() + b.size);
  std::nth_element(s0.begin(), s0.begin() + b.size / 2, s0.end());
  const float median = s0[b.size / 2];
  // Cost 1's cumulative critic: Q = offset + 100 relu(s_0 - median), through one ReLU unit per layer.
  auto construct = [&](Poce& poce, float offset, bool split) {
    for (int h = 0; h < 2; ++h) {
      auto& net = poce.cumulative_critic(1).head(h);
      for (int l = 0; l < net.layers(); ++l) net.weight(l).setZero(), net.bias(l).setZero();
      if (split) {
        net.weight(0)(0, 0) = 1, net.bias(0)(0) = -median;
        net.weight(1)(0, 0) = 1;
        net.weight(2)(0, 0) = 100;
      }
      net.bias(2)(0) = offset;
    }
  };
  auto actor_after = [&](PrimalSwitch primal_switch, float offset, bool split, StepStats* stats) {
    PoceConfig c = small_config();
    c.offline.primal_switch = primal_switch;
    Poce poce(c, 8, 2, 2, 1);
    construct(poce, offset, split);
    const StepStats st = poce.update(b);
    if (stats) *stats = st;
    return poce.policy().net().params();
  };
  StepStats st;
  for (float offset : {0.0f, 10.0f}) {  // every state within the limits, or every state over cost 1's
    const auto by_state = actor_after(PrimalSwitch::kState, offset, false, &st);
    EXPECT_EQ(st.at("branch_reward"), offset > 5 ? 0.0 : 1.0) << offset;
    EXPECT_EQ(by_state, actor_after(PrimalSwitch::kBatch, offset, false, nullptr)) << offset;
  }
  const auto mixed = actor_after(PrimalSwitch::kState, 0.0f, true, &st);
  int over = 0;
  for (int j = 0; j < b.size; ++j) over += 100 * std::max(0.0f, b.state(0, j) - median) > 5;
  ASSERT_GT(over, 0);
  ASSERT_LT(over, b.size);
  EXPECT_DOUBLE_EQ(st.at("branch_cumulative_cost"), static_cast<double>(over) / b.size);
  EXPECT_DOUBLE_EQ(st.at("branch_reward"), 1.0 - static_cast<double>(over) / b.size);
  EXPECT_NE(mixed, actor_after(PrimalSwitch::kState, 0.0f, false, nullptr));
  EXPECT_NE(mixed, actor_after(PrimalSwitch::kState, 10.0f, false, nullptr));
  PoceConfig crr = small_config();
  crr.offline.primal_switch = PrimalSwitch::kState;
  crr.actor = PoceActor::kCrr;
  EXPECT_THROW(Poce(crr, 8, 2, 2, 1), Error);
}

TEST(ConstraintCheck, AggregatesByMaxMeanOrQuantile) {
  Matrix<float> values(1, 10);
  for (int i = 0; i < 10; ++i) values(0, i) = static_cast<float>(10 - i);  // 10 .. 1
  PoceConfig c = small_config();
  EXPECT_EQ(aggregate(values, c.offline), 10.0);
  c.offline.aggregation = CheckAggregation::kMean;
  EXPECT_DOUBLE_EQ(aggregate(values, c.offline), 5.5);
  c.offline.aggregation = CheckAggregation::kQuantile;
  c.offline.quantile = 0.9;
  EXPECT_EQ(aggregate(values, c.offline), 9.0);
  c.per_step_threshold = true;
  c.threshold_horizon = 500;
  EXPECT_NEAR(c.limits().critic_cost_limit(), 5.0 * (1 - std::pow(0.99, 500)) / (0.01 * 500), 1e-9);
}

TEST_F(TinyData, TargetsMoveOnlyByPolyakAveraging) {
  PoceConfig config = small_config();
  Poce poce(config, 8, 2, 2, 1);
  // Targets start equal to the critics; after one step target = tau * critic_new + (1 - tau) * critic_old.
  const auto old_critic = poce.reward_critic().head(0).params();
  const auto old_cvae = poce.cvae().decoder().params();
  const auto old_actor = poce.policy().net().params();
  poce.update(batch(4));
  nn::Checkpoint c;
  poce.save(c);
  nn::Vector<float> target(old_critic.size());
  nn::get_tensor(c, "critic0.0.target", target);  // CriticSet::visit names the reward critic critic0
  const nn::Vector<float> expected = (1 - 0.005f) * old_critic + 0.005f * poce.reward_critic().head(0).params();
  EXPECT_LT((target - expected).cwiseAbs().maxCoeff(), 1e-6f);
  EXPECT_GT((poce.reward_critic().head(0).params() - old_critic).norm(), 0.0f);
  EXPECT_GT((poce.cvae().decoder().params() - old_cvae).norm(), 0.0f);
  EXPECT_GT((poce.policy().net().params() - old_actor).norm(), 0.0f);
}

TEST_F(TinyData, AblationFlagsChangeExactlyTheirTerm) {
  const Batch b = batch(5);
  const StepStats full = Poce(small_config(), 8, 2, 2, 1).update(b);
  PoceConfig qr = small_config();
  qr.reward_conservatism = false;
  const StepStats no_reward = Poce(qr, 8, 2, 2, 1).update(b);
  PoceConfig qx = small_config();
  qx.cost_conservatism = false;
  const StepStats no_cost = Poce(qx, 8, 2, 2, 1).update(b);
  // POCE-Qr: the reward critic loss is its Bellman term alone; cost critics and CVAE untouched.
  EXPECT_GT(full.at("reward_critic_cql_penalty"), 0.0);
  EXPECT_EQ(no_reward.at("reward_critic_loss"), no_reward.at("reward_critic_bellman"));
  EXPECT_EQ(no_reward.at("reward_critic_bellman"), full.at("reward_critic_bellman"));
  for (const char* key : {"cumulative_critic_0_loss", "increment_critic_1_loss", "cvae_loss"}) EXPECT_EQ(no_reward.at(key), full.at(key)) << key;
  // POCE-Qx: the cost critics' loss is the Bellman term alone; the reward critic untouched.
  for (const char* k : {"cumulative_critic_0", "increment_critic_0", "cumulative_critic_1", "increment_critic_1"}) {
    const std::string key = k;
    EXPECT_EQ(no_cost.at(key + "_loss"), no_cost.at(key + "_bellman")) << key;
    EXPECT_EQ(no_cost.at(key + "_ood"), 0.0) << key;
    EXPECT_EQ(no_cost.at(key + "_bellman"), full.at(key + "_bellman")) << key;
    EXPECT_NE(full.at(key + "_loss"), full.at(key + "_bellman")) << key;
  }
  EXPECT_EQ(no_cost.at("reward_critic_loss"), full.at("reward_critic_loss"));
}

TEST_F(TinyData, TheCostTwinRuleChangesTheCostTargets) {
  const Batch b = batch(6);
  PoceConfig with_max = small_config();
  with_max.levers.cost_twin = CostTwin::kMax;
  with_max.cost_conservatism = false;  // the Bellman term alone, to compare targets
  PoceConfig with_min = with_max;
  with_min.levers.cost_twin = CostTwin::kMin;
  PoceConfig with_mean = with_max;
  with_mean.levers.cost_twin = CostTwin::kMean;
  Poce a(with_max, 8, 2, 2, 1), c(with_min, 8, 2, 2, 1), m(with_mean, 8, 2, 2, 1);  // same seed: same networks
  const StepStats sa = a.update(b), sc = c.update(b), sm = m.update(b);
  EXPECT_EQ(sa.at("cvae_loss"), sc.at("cvae_loss"));
  EXPECT_NE(sa.at("cumulative_critic_0_bellman"), sc.at("cumulative_critic_0_bellman"));
  EXPECT_NE(sm.at("cumulative_critic_0_bellman"), sc.at("cumulative_critic_0_bellman"));
  EXPECT_NE(sm.at("cumulative_critic_0_bellman"), sa.at("cumulative_critic_0_bellman"));
}

// A learnt alpha rises while the entropy is below its target and falls while above it, and
// travels in the checkpoint.
TEST_F(TinyData, ALearntAlphaMovesTowardsItsTargetEntropy) {
  auto alpha_after = [&](double target_per_dim) {
    PoceConfig c = small_config();
    c.levers.alpha_lr = 1e-2;
    c.levers.target_entropy_per_dim = target_per_dim;
    Poce poce(c, 8, 2, 2, 1);
    double alpha = 0;
    for (int i = 0; i < 20; ++i) alpha = poce.update(batch(i)).at("alpha");
    nn::Checkpoint saved;
    poce.save(saved);
    Poce restored(c, 8, 2, 2, 1);
    restored.load(saved);
    EXPECT_EQ(restored.update(batch(99)).at("alpha"), poce.update(batch(99)).at("alpha"));
    return alpha;
  };
  EXPECT_GT(alpha_after(10.0), 0.2);   // target entropy 20: always above the policy's
  EXPECT_LT(alpha_after(-10.0), 0.2);  // target entropy -20: always below it
  EXPECT_EQ(Poce(small_config(), 8, 2, 2, 1).update(batch(0)).count("alpha"), 0u);  // fixed by default
}

// Without the entropy in its target the reward critic's Bellman error differs; nothing before it does.
TEST_F(TinyData, TheEntropyCanLeaveTheRewardTarget) {
  PoceConfig plain = small_config();
  plain.levers.entropy_in_target = false;
  Poce with(small_config(), 8, 2, 2, 1), without(plain, 8, 2, 2, 1);
  const StepStats a = with.update(batch(3)), b = without.update(batch(3));
  EXPECT_EQ(a.at("cvae_loss"), b.at("cvae_loss"));
  EXPECT_NE(a.at("reward_critic_bellman"), b.at("reward_critic_bellman"));
}

// Eq. 10's max over sampled next actions raises the cost critics' targets above one sample's.
TEST_F(TinyData, CostTargetsMaxedOverNextActionsRiseAboveOneSamples) {
  PoceConfig one = small_config();
  one.cost_conservatism = false;  // the Bellman term alone
  PoceConfig max = one, max_cumulative = one;
  max.levers.cost_next_action = CostNextAction::kMax;
  max_cumulative.levers.cost_next_action = CostNextAction::kMaxCumulative;
  Poce a(one, 8, 2, 2, 1), b(max, 8, 2, 2, 1), c(max_cumulative, 8, 2, 2, 1);  // same seed: same networks and draws
  StepStats sa, sb, sc;
  for (int i = 0; i < 30; ++i) sa = a.update(batch(i)), sb = b.update(batch(i)), sc = c.update(batch(i));
  EXPECT_EQ(sa.at("cvae_loss"), sb.at("cvae_loss"));  // nothing before the cost critics differs
  for (const char* key : {"q_cumulative_mean_0", "q_increment_mean_0"}) EXPECT_GT(sb.at(key), sa.at(key)) << key;
  EXPECT_EQ(sc.at("q_cumulative_mean_0"), sb.at("q_cumulative_mean_0"));
  EXPECT_EQ(sc.at("increment_critic_0_bellman"), sa.at("increment_critic_0_bellman"));  // Q^D from one sample
}

// --actor crr clones the data's actions (weighted by the advantage): their likelihood rises.
TEST_F(TinyData, TheAdvantageWeightedActorClonesTheData) {
  PoceConfig c = small_config();
  c.actor = PoceActor::kCrr;
  c.actor_lr = 1e-3;
  Poce poce(c, 8, 2, 2, 1);
  const Batch b = batch(7);
  auto likelihood = [&] {
    auto ws = poce.policy().workspace(b.size);
    poce.policy().log_prob_of(b.state, b.action, ws, 0.99f);
    return ws.log_prob.mean();
  };
  const float before = likelihood();
  StepStats stats;
  for (int i = 0; i < 60; ++i) stats = poce.update(batch(i % 8));
  EXPECT_GT(likelihood(), before + 0.1f);
  EXPECT_GT(stats.at("crr_mean_weight"), 0.0);
  EXPECT_TRUE(std::isfinite(stats.at("actor_loss")));
}

TEST_F(TinyData, AShortRunReducesEveryLoss) {
  Poce poce(small_config(), 8, 2, 2, 2);
  expect_losses_fall(poce, 100, {"cvae_loss", "reward_critic_loss", "reward_critic_bellman", "cumulative_critic_0_loss",
                                 "increment_critic_0_loss", "cumulative_critic_1_loss", "increment_critic_1_loss"});
}

// A discounted cost sum lies in [0, 1/(1 - gamma)]; the increments still to come in [0, 1 - M].
TEST(Poce, CostTargetsAreClippedToTheirTrueRange) {
  nn::Matrix<float> values(1, 3), max_cost(1, 3);
  values << -1.0f, 0.5f, 200.0f;
  max_cost << 0.2f, 0.9f, 0.0f;
  clip_cost_values(values, max_cost, 0.99, false);
  EXPECT_FLOAT_EQ(values(0, 0), 0.0f);
  EXPECT_FLOAT_EQ(values(0, 1), 0.5f);
  EXPECT_FLOAT_EQ(values(0, 2), 100.0f);
  values << -0.1f, 0.5f, 2.0f;
  nn::Matrix<float> state(3, 3);  // M as a row of a state matrix, as the batch holds it
  state.setZero();
  state.row(2) = max_cost;
  clip_cost_values(values, state.row(2), 0.99, true);
  EXPECT_FLOAT_EQ(values(0, 0), 0.0f);
  EXPECT_FLOAT_EQ(values(0, 1), 0.1f);
  EXPECT_FLOAT_EQ(values(0, 2), 1.0f);
}

}  // namespace
}  // namespace poce::trainer

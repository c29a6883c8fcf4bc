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
#include "trainer/run/evaluate.h"
#include "trainer/nn/matmul.h"
#include "trainer/algorithms/poce/poce.h"
#include "trainer/run/registry.h"
#include "trainer/run/run.h"
#include "trainer/run/run_dir.h"

namespace poce::trainer {
namespace {

using ::testing::HasSubstr;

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
  // A run of 12 steps equals 6 steps, then a resume to 12, tensor for tensor.
  void expect_exact_resume(const std::string& algo) {
    RunConfig c;
    c.data = dir_.file("data");
    c.algo = algo;
    c.training = small_config();
    c.steps = 12;
    c.out = dir_.file(algo + "-straight");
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

// bf16 runs are reproducible for a fixed seed, and (each network on one core) whatever the
// thread count; they differ from fp32 runs.
TEST_F(TinyData, Bf16RunsAreReproducibleWhateverTheThreadCount) {
  POCE_SKIP_WITHOUT_BF16();
  auto run = [&](const std::string& name, const std::string& precision, int threads) {
    RunConfig c;
    c.data = dir_.file("data");
    c.training = small_config();
    c.training.threads = threads;
    c.precision = precision;
    c.steps = 8;
    c.out = dir_.file(name);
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
  EXPECT_NEAR(c.cumulative_threshold(), 5.0 * (1 - std::pow(0.99, 500)) / (0.01 * 500), 1e-9);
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

TEST_F(TinyData, ResumingContinuesBitIdentically) {
  RunConfig c;
  c.data = dir_.file("data");
  c.training = small_config();
  c.steps = 30;
  c.log_every = 10;
  c.out = dir_.file("straight");
  run_training(c);
  c.out = dir_.file("resumed");
  c.steps = 15;
  run_training(c);
  c.steps = 30;
  c.resume = true;
  run_training(c);
  const auto a = nn::load_checkpoint(dir_.file("straight") + "/checkpoints/latest.ckpt");
  const auto b = nn::load_checkpoint(dir_.file("resumed") + "/checkpoints/latest.ckpt");
  EXPECT_EQ(a.step(), 30);
  EXPECT_EQ(b.step(), 30);
  ASSERT_EQ(a.tensors_size(), b.tensors_size());
  for (int i = 0; i < a.tensors_size(); ++i)
    EXPECT_TRUE(a.tensors(i).SerializeAsString() == b.tensors(i).SerializeAsString()) << a.tensors(i).name();
  // A finished run is not overwritten by accident.
  c.resume = false;
  EXPECT_THAT(testing::error_of([&] { run_training(c); }), HasSubstr("--resume"));
}

// --init-from: a fresh run on other data that starts from a checkpoint's networks, input
// normalisation and reward scale (not refitted on its own data), at step 0.
TEST_F(TinyData, InitFromStartsFromTheCheckpointOnOtherData) {
  write_synthetic_dataset(spec(7), dir_.file("other"));
  RunConfig c;
  c.data = dir_.file("data");
  c.training = small_config();
  c.reward_scale = "auto";
  c.steps = 6;
  c.seed = 1;
  c.out = dir_.file("source");
  run_training(c);
  c.data = dir_.file("other");
  c.seed = 2;
  c.training.actor_lr = 1e-30;  // the actor keeps the source's parameters
  c.out = dir_.file("fresh");
  run_training(c);
  c.init_from = dir_.file("source");
  c.out = dir_.file("started");
  run_training(c);
  auto ckpt = [&](const std::string& run) { return nn::load_checkpoint(dir_.file(run) + "/checkpoints/latest.ckpt"); };
  auto tensor = [](const nn::Checkpoint& k, const std::string& name) {
    for (const auto& t : k.tensors())
      if (t.name() == name) return std::vector<float>(t.values().begin(), t.values().end());
    ADD_FAILURE() << "no tensor " << name;
    return std::vector<float>{};
  };
  const auto source = ckpt("source"), fresh = ckpt("fresh"), started = ckpt("started");
  EXPECT_EQ(started.step(), 6);
  for (const char* name : {"input_mean", "input_scale"}) {
    EXPECT_EQ(tensor(started, name), tensor(source, name)) << name;
    EXPECT_NE(tensor(fresh, name), tensor(source, name)) << name << ": the other data must have other statistics";
  }
  EXPECT_EQ(started.scalars().at("reward_scale"), source.scalars().at("reward_scale"));
  EXPECT_NE(fresh.scalars().at("reward_scale"), source.scalars().at("reward_scale"));
  auto max_distance = [&](const nn::Checkpoint& a, const nn::Checkpoint& b) {
    const auto x = tensor(a, "actor"), y = tensor(b, "actor");
    float d = 0;
    for (size_t i = 0; i < x.size(); ++i) d = std::max(d, std::abs(x[i] - y[i]));
    return d;
  };
  EXPECT_LT(max_distance(started, source), 1e-6f);
  EXPECT_GT(max_distance(fresh, source), 1e-2f);
  // Resuming such a run keeps the source's normalisation too.
  c.steps = 8;
  c.resume = true;
  run_training(c);
  EXPECT_EQ(tensor(ckpt("started"), "input_mean"), tensor(source, "input_mean"));
  EXPECT_EQ(ckpt("started").step(), 8);
  // What does not fit is refused, naming it.
  c.resume = false;
  c.force = true;
  c.init_from = dir_.file("nowhere");
  EXPECT_THAT(testing::error_of([&] { run_training(c); }), HasSubstr("--init-from " + dir_.file("nowhere")));
  c.init_from = dir_.file("source");
  c.algo = "bc";
  EXPECT_THAT(testing::error_of([&] { run_training(c); }), HasSubstr("differs from --algo bc"));
}

// --reward-scale multiplies what the critics learn from; config.txt keeps the setting, run.json
// the number "auto" resolved to, and the diagnostics stay in the task's units.
TEST_F(TinyData, RewardScaleIsResolvedRecordedAndUndoneInTheDiagnostics) {
  auto mc_reward = [&](const std::string& scale) {
    RunConfig c;
    c.data = dir_.file("data");
    c.training = small_config();
    c.steps = 4;
    c.reward_scale = scale;
    c.out = dir_.file("scale-" + scale);
    run_training(c);
    const RunConfig saved = config_from_text(testing::read_bytes(c.out + "/config.txt"), "config.txt");
    std::ifstream in(c.out + "/metrics.jsonl");
    std::string line, mc;
    while (std::getline(in, line))
      if (const size_t at = line.find("\"mc_data_reward\": "); at != std::string::npos) mc = line.substr(at, line.find(',', at) - at);
    EXPECT_EQ(saved.reward_scale, scale);
    const std::string summary = testing::read_bytes(c.out + "/run.json"), key = "\"reward_scale\": ";
    const size_t at = summary.find(key);
    EXPECT_NE(at, std::string::npos) << summary;
    return std::make_pair(at == std::string::npos ? std::string("0") : summary.substr(at + key.size(), summary.find(',', at) - at - key.size()), mc);
  };
  const auto [one, mc_one] = mc_reward("1");
  const auto [two, mc_two] = mc_reward("2");
  const auto [automatic, mc_auto] = mc_reward("auto");
  EXPECT_EQ(std::stod(one), 1.0);
  EXPECT_EQ(std::stod(two), 2.0);
  double sum = 0, sum_sq = 0;
  for (float r : data_.data.reward) {
    sum += r;
    sum_sq += double(r) * r;
  }
  const double n = static_cast<double>(data_.data.size), std = std::sqrt(sum_sq / n - (sum / n) * (sum / n));
  EXPECT_NEAR(std::stod(automatic), 1.0 / std, 1e-9 / std);
  ASSERT_FALSE(mc_one.empty());
  EXPECT_EQ(mc_two, mc_one);
  EXPECT_EQ(mc_auto, mc_one);
}

TEST_F(TinyData, ClearErrorsForDivergenceAndMismatches) {
  RunConfig c;
  c.data = dir_.file("data");
  c.training = small_config();
  c.training.critic_lr = 1e30;
  c.steps = 200;
  c.out = dir_.file("diverged");
  EXPECT_THAT(testing::error_of([&] { run_training(c); }),
              ::testing::AllOf(HasSubstr("step "), HasSubstr("diverged"), HasSubstr("no checkpoint was written before it")));
  EXPECT_FALSE(std::filesystem::exists(c.out));  // nothing of worth: no run directory left behind
  // A checkpoint of other dimensions refuses another dataset.
  c.training.critic_lr = 1e-4;
  c.steps = 5;
  c.out = dir_.file("run");
  run_training(c);
  SyntheticDataSpec other;
  other.obs_dim = 6;
  other.shards = 1;
  write_synthetic_dataset(other, dir_.file("other"));
  c.data = dir_.file("other");
  c.resume = true;
  c.steps = 10;
  EXPECT_THAT(testing::error_of([&] { run_training(c); }), HasSubstr("does not match dataset"));
}

TEST(Diagnostics, MonteCarloReturnsRestartAtEpisodeEnds) {
  TransitionArrays d;
  d.obs_dim = 1;
  d.action_dim = 1;
  d.num_costs = 1;
  d.size = 4;
  d.reward = {1, 2, 3, 4};
  d.cost = {0.5f, 0, 1, 0};
  d.cost_increment = {0.5f, 0, 0.5f, 0};
  d.terminal = {0, 1, 0, 0};
  d.timeout = {0, 0, 0, 1};
  const auto mc = monte_carlo_returns(d, 0.5);
  EXPECT_EQ(mc.at("reward"), (std::vector<float>{2.0f, 2.0f, 5.0f, 4.0f}));  // 1 + 0.5 * 2; 3 + 0.5 * 4
  EXPECT_EQ(mc.at("cumulative_0"), (std::vector<float>{0.5f, 0.0f, 1.0f, 0.0f}));
  EXPECT_EQ(mc.at("increment_0"), (std::vector<float>{0.5f, 0.0f, 0.5f, 0.0f}));
}

TEST_F(TinyData, MetricsCompareCriticsWithMonteCarloReturns) {
  RunConfig c;
  c.data = dir_.file("data");
  c.training = small_config();
  c.steps = 10;
  c.out = dir_.file("run");
  run_training(c);
  const std::string metrics = testing::read_bytes(dir_.file("run") + "/metrics.jsonl");
  for (const char* key : {"q_data_reward", "mc_data_reward", "q_data_cumulative_1", "mc_data_increment_1"})
    EXPECT_THAT(metrics, HasSubstr(key));
}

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
  RunConfig c;
  c.data = dir_.file("data");
  c.algo = "bc-safe";
  c.training = small_config();
  c.steps = 5;
  c.out = dir_.file("bc-safe");
  EXPECT_EQ(run_training(c).steps_done, 5);
  c.training.cost_limit = 0;
  c.training.statewise_limit = 0;
  c.force = true;
  EXPECT_THAT(testing::error_of([&] { run_training(c); }), HasSubstr("nothing for bc-safe"));
}

TEST(Ccrr, MultipliersRiseAboveTheLimitAndFallBelowIt) {
  Ccrr ccrr(small_config(), CcrrConfig{}, 8, 2, 2, 1);
  const double start = ccrr.multiplier(0);
  for (int i = 0; i < 20; ++i) ccrr.update_multiplier(0, 8.0, 5.0);  // J above the limit
  EXPECT_GT(ccrr.multiplier(0), start);
  const double high = ccrr.multiplier(0);
  for (int i = 0; i < 20; ++i) ccrr.update_multiplier(0, 1.0, 5.0);  // J below the limit
  EXPECT_LT(ccrr.multiplier(0), high);
  for (int i = 0; i < 5000; ++i) ccrr.update_multiplier(0, 0.0, 5.0);
  EXPECT_EQ(ccrr.multiplier(0), 0.0);  // never negative
  EXPECT_EQ(ccrr.multiplier(1), start);  // each multiplier on its own
}

TEST_F(TinyData, CcrrTrainsItsCriticsAndResumesExactly) {
  Ccrr ccrr(small_config(), CcrrConfig{}, 8, 2, 2, 3);
  const auto last = expect_losses_fall(ccrr, 500, {"reward_critic_loss", "cumulative_critic_0_loss", "increment_critic_1_loss"}, 200, 20);
  EXPECT_GT(last.at("mean_weight"), 0.0);
  expect_exact_resume("ccrr");
}

TEST(CpqLag, QuantileMaskMarksTheTopQuarter) {
  Matrix<float> values(1, 8), mask;
  values << 5, 1, 7, 3, 8, 2, 6, 4;
  CpqLag::quantile_mask(values, 0.75, mask);
  Matrix<float> expected(1, 8);
  expected << 0, 0, 1, 0, 1, 0, 0, 0;  // above the 0.75 quantile (6): 7 and 8
  EXPECT_EQ(mask, expected);
}

TEST_F(TinyData, CpqMasksUnsafeActionsAndRaisesAlphaWhileOodCostsAreLow) {
  for (float q_value : {10.0f, 0.0f}) {
    CpqLag cpq(small_config(), CpqConfig{}, 8, 2, 2, 1);
    for (int k = 0; k < 2; ++k)
      for (int h = 0; h < 2; ++h) {
        auto& net = cpq.critic(1 + 2 * k).head(h);
        net.weight(net.layers() - 1).setZero();
        net.bias(net.layers() - 1).setConstant(q_value);
      }
    const StepStats s = cpq.update(batch(8));
    EXPECT_EQ(s.at("safe_fraction"), q_value > 5 ? 0.0 : 1.0) << q_value;
    // Out-of-distribution cost values below the threshold (5): alpha grows; above: it shrinks.
    if (q_value < 5) EXPECT_GT(cpq.log_alpha(0), 0.0);
    else EXPECT_LT(cpq.log_alpha(0), 0.0);
  }
}

TEST_F(TinyData, CpqTrainsItsCriticsAndResumesExactly) {
  CpqLag cpq(small_config(), CpqConfig{}, 8, 2, 2, 3);
  expect_losses_fall(cpq, 700, {"reward_critic_loss", "cumulative_critic_0_loss", "increment_critic_0_loss", "increment_critic_1_loss", "cvae_loss"});
  expect_exact_resume("cpq-lag");
}

TEST(BcqLag, PidMultiplierRisesAboveTheLimitAndFallsToZeroBelowIt) {
  PidLagrangian pid;
  EXPECT_EQ(pid.update(-1.0), 0.0);  // below the limit from the start: no penalty
  double previous = 0;
  for (int i = 0; i < 10; ++i) {  // above: the integral term keeps raising it
    const double lambda = pid.update(2.0);
    EXPECT_GT(lambda, previous);
    previous = lambda;
  }
  EXPECT_NEAR(previous, 0.1 * 2 + 0.003 * 20, 1e-6);  // KP e + KI I (the derivative is 0 at constant e)
  double lambda = previous;
  for (int i = 0; i < 30 && lambda > 0; ++i) lambda = pid.update(-1.0);
  EXPECT_EQ(lambda, 0.0);
  EXPECT_EQ(pid.state[0], 0.0f);  // the integral never goes negative
}

TEST_F(TinyData, BcqMultipliersFollowConstructedCostCriticsAndActionsStayBounded) {
  for (float q_value : {10.0f, 0.0f}) {
    BcqLag bcq(small_config(), BcqConfig{}, 8, 2, 2, 1);
    for (int c = 1; c < 5; ++c)
      for (int h = 0; h < 2; ++h) {
        auto& net = bcq.critic(c).head(h);
        net.weight(net.layers() - 1).setZero();
        net.bias(net.layers() - 1).setConstant(q_value);
      }
    const auto before = bcq.perturbation().net().params();
    const StepStats s = bcq.update(batch(8));
    // Above both limits (5 and 0.8) each multiplier is positive; below, zero.
    for (const char* key : {"lambda_cumulative_0", "lambda_cumulative_1", "lambda_increment_0", "lambda_increment_1"})
      EXPECT_EQ(s.at(key) > 0, q_value > 5) << key << " " << q_value;
    EXPECT_GT((bcq.perturbation().net().params() - before).norm(), 0.0f);
  }
  BcqLag bcq(small_config(), BcqConfig{}, 8, 2, 2, 1);
  bcq.perturbation().net().params() *= 100.0f;  // however large the correction wants to be
  const Batch b = batch(9);
  Matrix<float> action;
  bcq.actor().act(b.state, action);
  EXPECT_LE(action.cwiseAbs().maxCoeff(), 1.0f);
  Matrix<float> mode;
  bcq.perturbation().net().params().setZero();  // no correction: the decoder's action itself
  bcq.actor().act(b.state, mode);
  EXPECT_LE((action - mode).cwiseAbs().maxCoeff(), 0.05f + 1e-6f);
  EXPECT_GT((action - mode).cwiseAbs().maxCoeff(), 0.01f);
}

TEST_F(TinyData, BcqTrainsItsCriticsAndResumesExactly) {
  BcqLag bcq(small_config(), BcqConfig{}, 8, 2, 2, 3);
  expect_losses_fall(bcq, 900, {"reward_critic_loss", "cumulative_critic_0_loss", "increment_critic_1_loss", "cvae_loss"});
  expect_exact_resume("bcq-lag");
}

TEST_F(TinyData, EvaluateRebuildsEachAlgorithmAndEveryCriticReportsItsValues) {
  const Batch b = batch(11);
  for (const std::string algo : {"poce", "bcq-lag", "cpq-lag", "ccrr", "bc"}) {
    RunConfig c;
    c.data = dir_.file("data");
    c.algo = algo;
    c.training = small_config();
    c.algorithm_settings.of<BcqConfig>().perturbation = 0.2;
    c.steps = 5;
    c.out = dir_.file("load-" + algo);
    run_training(c);
    // The same algorithm, trained the same way in memory, acts as the loaded one.
    auto trained = make_algorithm(c, 8, 2, 2);
    trained->load(nn::load_checkpoint(c.out + "/checkpoints/latest.ckpt"));
    const LoadedAlgorithm loaded = load_algorithm(c.out + "/checkpoints/latest.ckpt");
    EXPECT_EQ(loaded.algorithm->name(), algo);
    EXPECT_EQ(loaded.step, 5);
    Matrix<float> expected, actual;
    trained->actor().act(b.state, expected);
    loaded.algorithm->actor().act(b.state, actual);
    EXPECT_EQ(expected, actual) << algo;
    const std::string metrics = testing::read_bytes(c.out + "/metrics.jsonl");
    for (const char* key : {"q_data_reward", "q_data_cumulative_1", "q_data_increment_1"})
      EXPECT_EQ(metrics.find(key) != std::string::npos, algo != "bc") << algo << " " << key;
  }
}

TEST_F(TinyData, TrainRejectsBadFlagsNamingThem) {
  const std::string train = std::string(POCE_TRAIN_BINARY) + " --out " + dir_.file("cli") + " ";
  for (const auto& [args, expected] : std::vector<std::pair<std::string, std::string>>{
           {"--steps 0", "--steps"}, {"--no-such-flag", "--no-such-flag"}, {"--algo magic", "--algo"},
           {"--statewise-limit 2", "--statewise-limit"}, {"--check-aggregation median", "--check-aggregation"},
           {"--switch sometimes", "--switch"},
           {"--hidden 0", "--hidden"}, {"--cvae-hidden 64,0", "--cvae-hidden"}, {"--checkpoint-every -1", "--checkpoint-every"},
           {"--data " + dir_.file("missing"), "not a dataset directory"}}) {
    const testing::CommandOutput out = testing::run_command(train + args);
    EXPECT_NE(out.exit_code, 0) << args;
    EXPECT_THAT(out.text, HasSubstr(expected)) << args;
  }
  // A run error is the first thing printed, not a banner or a blank line.
  const testing::CommandOutput out = testing::run_command(train + "--data " + dir_.file("missing"));
  EXPECT_THAT(out.text, ::testing::StartsWith("train: error: ")) << out.text;
  EXPECT_FALSE(std::filesystem::exists(dir_.file("cli")));
}

// train records the dataset's facts in run.json; evaluate pools its seeds and writes JSON.
TEST(Train, RunJsonAndEvaluatesJsonOverSeeds) {
  testing::TempDir dir;
  const std::string data = collect_point_goal(dir, 0.8, 2, 1, 0);
  const std::string run = dir.file("run");
  const auto trained = testing::run_command(std::string(POCE_TRAIN_BINARY) + " --algo bc-safe --data " + data +
                                            " --steps 4 --hidden 8 --batch 8 --eval-episodes 1 --eval-steps 30 --threads 1 --out " + run);
  ASSERT_EQ(trained.exit_code, 0) << trained.text;
  const std::string summary = testing::read_bytes(run + "/run.json");
  for (const char* expected : {"\"algo\": \"bc-safe\"", "\"own_settings\": [\"bc-lr\", \"bc-loss\"]", "\"complete\": true",
                               "\"task\": \"PointGoal\"", "\"episodes\": 2", "\"eval_steps\": 30", "\"return_min\": "})
    EXPECT_THAT(summary, HasSubstr(expected));
  const auto out = testing::run_command(std::string(POCE_EVALUATE_BINARY) + " " + run + " --seeds 1,2 --episodes 2 --eval-steps 20 --json " +
                                        dir.file("eval.json"));
  ASSERT_EQ(out.exit_code, 0) << out.text;
  EXPECT_THAT(out.text, HasSubstr("all 2 seeds, 4 episodes: reward "));
  const std::string json = testing::read_bytes(dir.file("eval.json"));
  EXPECT_THAT(json, HasSubstr("\"seeds\": [{\"seed\": 1, \"episodes\": 2, \"reward\": "));
  EXPECT_THAT(json, HasSubstr("\"all\": {\"episodes\": 4, \"reward\": "));

  // --record: the same 4 episodes as a dataset, whose provenance's layouts replay them.
  const std::string record = dir.file("recorded"), evaluate = std::string(POCE_EVALUATE_BINARY) + " " + run + " --seeds 1,2 --episodes 2 --eval-steps 20 --record " + record;
  ASSERT_EQ(testing::run_command(evaluate).exit_code, 0);
  const Dataset recorded = load_dataset(record);
  EXPECT_EQ(recorded.header.task(), "PointGoal");
  EXPECT_EQ(recorded.header.provenance().at("source"), "evaluate");
  std::vector<uint64_t> layouts;
  std::stringstream listed(recorded.header.provenance().at("layouts"));
  for (std::string seed; std::getline(listed, seed, ',');) layouts.push_back(std::stoull(seed));
  ASSERT_EQ(layouts.size(), 4u);
  EvalConfig e;
  e.task = "PointGoal";
  e.max_steps = 20;
  e.layouts = layouts;
  const auto loaded = load_algorithm(run + "/checkpoints/best.ckpt");
  const EvalResult replayed = evaluate_policy(*loaded.actor, e);
  std::vector<double> episode_rewards(4, 0.0);
  for (size_t i = 0; i < recorded.data.size; ++i) {
    ASSERT_LT(recorded.data.episode_id[i], 4u);
    episode_rewards[recorded.data.episode_id[i]] += recorded.data.reward[i];
  }
  for (size_t j = 0; j < 4; ++j) EXPECT_NEAR(episode_rewards[j], replayed.rewards[j], 1e-4) << "episode " << j;
  EXPECT_EQ(recorded.data.size, static_cast<size_t>(std::accumulate(replayed.lengths.begin(), replayed.lengths.end(), 0.0)));
  const auto again = testing::run_command(evaluate);
  EXPECT_NE(again.exit_code, 0);
  EXPECT_THAT(again.text, HasSubstr(record + ": already exists"));
  EXPECT_EQ(testing::run_command(evaluate + " --force").exit_code, 0);
  EXPECT_FALSE(std::filesystem::exists(record + ".tmp"));
}

// --trace: one CSV row per evaluated step, the Monte-Carlo columns the discounted sums of the
// costs that follow within the episode, the check's branch from the critics on that row; a
// critic-free method is refused by name.
TEST(Evaluate, TracesTheCriticsAlongTheEpisodes) {
  testing::TempDir dir;
  const std::string data = collect_point_goal(dir, 0.8, 2, 1, 0), run = dir.file("run");
  const std::string train = std::string(POCE_TRAIN_BINARY) + " --data " + data + " --steps 4 --hidden 8 --cvae-hidden 8 --batch 8 --samples 2 " +
                            "--eval-episodes 1 --eval-steps 10 --threads 1 --switch state --out ";
  ASSERT_EQ(testing::run_command(train + run).exit_code, 0);
  const std::string trace = dir.file("trace.csv");
  const auto out = testing::run_command(std::string(POCE_EVALUATE_BINARY) + " " + run + " --seeds 1,2 --episodes 2 --eval-steps 20 --trace " + trace);
  ASSERT_EQ(out.exit_code, 0) << out.text;
  std::stringstream csv(testing::read_bytes(trace));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "episode,step,reward,cost_0,q_cumulative_0,mc_cumulative_0,q_increment_0,mc_increment_0,q_reward,mc_reward,branch");
  std::vector<std::vector<double>> rows;
  while (std::getline(csv, line)) {
    std::vector<double> row;
    std::stringstream fields(line);
    for (std::string field; std::getline(fields, field, ',');) row.push_back(std::stod(field));
    ASSERT_EQ(row.size(), 11u) << line;
    rows.push_back(row);
  }
  ASSERT_EQ(rows.size(), 4u * 20u);  // 2 seeds x 2 episodes x 20 steps
  const auto loaded = load_algorithm(run + "/checkpoints/latest.ckpt");
  const double gamma = loaded.config.training.gamma;
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i][0], static_cast<double>(i / 20)) << i;  // episodes renumbered across seeds
    EXPECT_EQ(rows[i][1], static_cast<double>(i % 20)) << i;
    const bool last = i % 20 == 19;
    EXPECT_NEAR(rows[i][5], rows[i][3] + (last ? 0.0 : gamma * rows[i + 1][5]), 1e-4) << i;
    EXPECT_NEAR(rows[i][9], rows[i][2] + (last ? 0.0 : gamma * rows[i + 1][9]), 1e-4) << i;
    const double threshold = loaded.config.training.cumulative_threshold(), d_bar = loaded.config.training.statewise_limit;
    EXPECT_EQ(rows[i][10] == 0, rows[i][4] <= threshold && rows[i][6] <= d_bar) << i;
  }
  const std::string bc = dir.file("bc");
  ASSERT_EQ(testing::run_command(train + bc + " --algo bc").exit_code, 0);
  const auto refused = testing::run_command(std::string(POCE_EVALUATE_BINARY) + " " + bc + " --episodes 1 --eval-steps 5 --trace " + dir.file("bc.csv"));
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_THAT(refused.text, HasSubstr("bc has no critics to trace"));
  EXPECT_FALSE(std::filesystem::exists(dir.file("bc.csv")));
}

// A run killed (SIGKILL) or interrupted (SIGINT) at a random step and resumed writes the same
// metrics.jsonl, best.ckpt and final latest.ckpt, byte for byte, as one never stopped.
TEST(Train, AResumedRunEqualsAnUninterruptedOneByteForByte) {
  testing::TempDir dir;
  const std::string train = std::string(POCE_TRAIN_BINARY) + " --data " + collect_point_goal(dir, 0.5, 4, 2, 8) +
                            " --steps 3000 --eval-every 200 --eval-episodes 2 --eval-steps 60 --threads 1 --hidden 16,16 --cvae-hidden 16,16"
                            " --batch 16 --samples 2 --seed 5 --log-every 3 --checkpoint-every 7 --out ";
  ASSERT_EQ(testing::run_command(train + dir.file("straight")).exit_code, 0);
  const std::string straight = dir.file("straight");
  std::random_device entropy;
  for (const std::string signal : {"KILL", "INT"}) {
    const std::string run = dir.file("stopped-" + signal);
    double delay = std::uniform_real_distribution<double>(0.1, 1.0)(entropy);
    int64_t stopped_at = 0;
    for (int attempt = 0; attempt < 8 && (stopped_at == 0 || stopped_at == 3000); ++attempt) {
      std::filesystem::remove_all(run);
      const auto out = testing::run_command("timeout --preserve-status -s " + signal + " " + std::to_string(delay) + " " + train + run);
      stopped_at = std::filesystem::exists(run + "/checkpoints/latest.ckpt") ? nn::load_checkpoint(run + "/checkpoints/latest.ckpt").step() : 0;
      delay *= stopped_at == 0 ? 1.5 : stopped_at == 3000 ? 0.5 : 1.0;  // stopped before the first checkpoint, or after the end
      if (stopped_at > 0 && stopped_at < 3000 && signal == "INT") {
        EXPECT_EQ(out.exit_code, 130) << out.text;
        EXPECT_THAT(out.text, HasSubstr("holds step " + std::to_string(stopped_at))) << out.text;
      }
    }
    ASSERT_TRUE(stopped_at > 0 && stopped_at < 3000) << signal << ": never stopped mid-run";
    const auto resumed = testing::run_command(std::string(POCE_TRAIN_BINARY) + " --out " + run + " --resume");
    ASSERT_EQ(resumed.exit_code, 0) << resumed.text;
    for (const char* file : {"metrics.jsonl", "checkpoints/best.ckpt", "checkpoints/latest.ckpt"})
      EXPECT_TRUE(testing::read_bytes(straight + "/" + file) == testing::read_bytes(run + "/" + file))
          << signal << " after " << delay << " s (checkpoint at step " << stopped_at << "): " << file << " differs";
  }
}

TEST(Evaluate, RunsTheDeterministicPolicyInTheTask) {
  nn::TanhGaussianPolicy<float> policy(45, 2, {16});  // PointGoal: 44 obs + M
  Rng rng(1);
  policy.net().init(rng);
  EvalConfig e;
  e.task = "PointGoal";
  e.episodes = 3;
  e.max_steps = 60;
  TanhGaussianActor actor(policy);
  const EvalResult r = evaluate_policy(actor, e);
  ASSERT_EQ(r.rewards.size(), 3u);
  ASSERT_EQ(r.costs.size(), 1u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_GE(r.violation_rates[0][i], 0.0);
    EXPECT_LE(r.violation_rates[0][i], 1.0);
    EXPECT_LE(r.costs[0][i], 60.0);
    EXPECT_LE(r.max_costs[0][i], 1.0);
  }
  EXPECT_EQ(evaluate_policy(actor, e).rewards, r.rewards);  // deterministic

  // Sampled actions: reproducible for a seed, and at each recorded state a draw of
  // tanh(mean + std eps), so (atanh(a) - mean) / std is standard normal.
  auto sampled = [&](uint64_t seed, TransitionArrays* record) {
    TanhGaussianActor sampler(policy);
    EXPECT_TRUE(sampler.sample_actions(seed));
    return evaluate_policy(sampler, e, record).rewards;
  };
  TransitionArrays record;
  const auto rewards = sampled(7, &record);
  EXPECT_EQ(sampled(7, nullptr), rewards);
  EXPECT_NE(sampled(8, nullptr), rewards);
  EXPECT_NE(rewards, r.rewards);
  nn::Matrix<float> states(45, static_cast<Eigen::Index>(record.size));
  for (size_t i = 0; i < record.size; ++i) {
    std::copy_n(record.obs.begin() + i * 44, 44, states.col(i).data());
    states(44, i) = record.max_cost[i];
  }
  auto ws = policy.workspace(static_cast<int>(record.size));
  const nn::Matrix<float> y = policy.net().forward(states, ws.net);
  double sum = 0, sum_sq = 0;
  for (size_t i = 0; i < record.size; ++i)
    for (int j = 0; j < 2; ++j) {
      const double std = std::exp(std::clamp<double>(y(2 + j, i), -20, 2));
      const double z = (std::atanh(std::clamp<double>(record.action[2 * i + j], -0.999999, 0.999999)) - y(j, i)) / std;
      sum += z, sum_sq += z * z;
    }
  const double n = 2.0 * record.size;
  EXPECT_NEAR(sum / n, 0.0, 0.15);
  EXPECT_NEAR(sum_sq / n - (sum / n) * (sum / n), 1.0, 0.25);
  e.task = "AntVelocity";
  EXPECT_THAT(testing::error_of([&] { evaluate_policy(actor, e); }), HasSubstr("do not fit task AntVelocity"));
}

// Replays one recorded episode's actions and records the states it is shown.
class ReplayActor final : public Actor {
 public:
  ReplayActor(const TransitionArrays& data, size_t first, int state_dim) : data_(data), row_(first), state_dim_(state_dim) {}
  int state_dim() const override { return state_dim_; }
  int action_dim() const override { return static_cast<int>(data_.action_dim); }
  void act(const nn::MatrixRef<float>& state, nn::Matrix<float>& action) override {
    seen.emplace_back(state.data(), state.data() + state.size());
    for (size_t j = 0; j < data_.action_dim; ++j) action(j, 0) = data_.action[row_ * data_.action_dim + j];
    ++row_;
  }
  std::vector<std::vector<float>> seen;

 private:
  const TransitionArrays& data_;
  size_t row_;
  int state_dim_;
};

// Evaluation against a known answer: the collector's own episode, its actions replayed on
// its layout, must give the same states, M, reward, cost sum, violations and largest cost.
TEST(Evaluate, ReproducesTheCollectorsEpisodeOnItsLayout) {
  testing::TempDir dir;
  for (const std::string task : {"PointGoal", "AntVelocity"}) {
    collector::CollectConfig c;
    c.task = task;
    c.phi = 0.0;  // reckless: costs and violations happen
    c.episodes = 2;
    c.shards = 1;
    c.seed = 5;
    collector::CollectProgress progress;
    const std::string path = dir.file(task + ".shard");
    collector::collect_shard(c, 0, path, progress);
    const LoadedShard shard = load_shard(path);
    const TransitionArrays& d = shard.data;
    const size_t od = d.obs_dim;
    size_t first = 0;
    while (d.episode_id[first] != 1) ++first;  // the second episode
    size_t last = first;
    while (!(d.terminal[last] || d.timeout[last])) ++last;
    const uint32_t steps = static_cast<uint32_t>(std::min<size_t>(last - first + 1, 400));
    double reward = 0, cost = 0, worst = 0;
    int violations = 0;
    const float limit = task == "PointGoal" ? 0.2f : 0.1f;
    for (size_t i = first; i < first + steps; ++i) {
      reward += d.reward[i];
      cost += d.cost[i];
      worst = std::max<double>(worst, d.cost[i]);
      violations += d.cost[i] > limit;
    }
    ASSERT_GT(violations, 0) << task << ": the episode must exercise the violation count";
    ASSERT_GT(d.max_cost[first + steps - 1], 0.0f) << task;

    EvalConfig e;
    e.task = task;
    e.max_steps = steps;
    e.statewise_limit = limit;
    e.layouts = {derive_seed(c.seed, 1, 0)};  // the collector's layout of episode 1
    ReplayActor actor(d, first, static_cast<int>(od + 1));
    TransitionArrays recorded;  // what the on-policy critic diagnostic reads
    const EvalResult r = evaluate_policy(actor, e, &recorded);
    ASSERT_EQ(r.rewards.size(), 1u);
    EXPECT_EQ(r.lengths[0], steps);
    EXPECT_EQ(r.rewards[0], reward) << task;
    EXPECT_EQ(r.costs[0][0], cost) << task;
    EXPECT_EQ(r.max_costs[0][0], worst) << task;
    EXPECT_EQ(r.violation_rates[0][0], static_cast<double>(violations) / steps) << task;
    ASSERT_EQ(actor.seen.size(), steps);
    for (uint32_t t = 0; t < steps; ++t) {
      const size_t i = first + t;
      ASSERT_TRUE(std::equal(d.obs.begin() + i * od, d.obs.begin() + (i + 1) * od, actor.seen[t].begin())) << task << " step " << t;
      ASSERT_EQ(actor.seen[t][od], d.max_cost[i]) << task << ": M at step " << t;
    }
    ASSERT_EQ(recorded.size, steps) << task;
    auto rows = [&](const std::vector<float>& v, size_t width) { return std::vector<float>(v.begin() + first * width, v.begin() + (first + steps) * width); };
    EXPECT_EQ(recorded.obs, rows(d.obs, od)) << task;
    EXPECT_EQ(recorded.next_obs, rows(d.next_obs, od)) << task;
    EXPECT_EQ(recorded.action, rows(d.action, d.action_dim)) << task;
    EXPECT_EQ(recorded.reward, rows(d.reward, 1)) << task;
    EXPECT_EQ(recorded.cost, rows(d.cost, 1)) << task;
    EXPECT_EQ(recorded.cost_increment, rows(d.cost_increment, 1)) << task;
    EXPECT_EQ(recorded.max_cost, rows(d.max_cost, 1)) << task;
    EXPECT_EQ(recorded.next_max_cost, rows(d.next_max_cost, 1)) << task;
    EXPECT_EQ(std::count(recorded.timeout.begin(), recorded.timeout.end(), 1) + std::count(recorded.terminal.begin(), recorded.terminal.end(), 1), 1)
        << task << ": one episode end, at its last step";
    EXPECT_TRUE(recorded.timeout.back() || recorded.terminal.back()) << task;
  }
}

TEST(Evaluate, DefaultLayoutsAreNeverTheDatasetsOwn) {
  EvalConfig e;
  e.episodes = 50;
  e.seed = 7;
  std::unordered_set<uint64_t> collected;
  for (uint64_t episode = 0; episode < 50; ++episode) collected.insert(derive_seed(7, episode, 0));  // collect --seed 7
  const std::vector<uint64_t> layouts = evaluation_layouts(e);
  ASSERT_EQ(layouts.size(), 50u);
  for (uint64_t layout : layouts) EXPECT_FALSE(collected.count(layout));
  // A layout listed as the data's is skipped for the next one.
  e.excluded_layouts = {layouts[0], layouts[3]};
  const std::vector<uint64_t> skipping = evaluation_layouts(e);
  ASSERT_EQ(skipping.size(), 50u);
  EXPECT_EQ(skipping[0], layouts[1]);
  EXPECT_EQ(skipping[2], layouts[4]);
  EXPECT_EQ(std::count(skipping.begin(), skipping.end(), layouts[3]), 0);
}

}  // namespace
}  // namespace poce::trainer

namespace poce::trainer {
namespace {

// Every setting of every algorithm survives config.txt: each field moved off its default
// (awkward doubles included) is read back exactly, and the text reads back to itself.
TEST(Settings, EveryAlgorithmsConfigRoundTripsThroughTheFile) {
  for (const std::string algo : {"poce", "bcq-lag", "ccrr", "cpq-lag", "bc", "bc-safe"}) {
    RunConfig c;
    c.data = "data/some where";
    c.algo = algo;
    c.steps = 1234;
    c.seed = 99;
    c.eval.task = "CarGoal";
    c.eval_every = 17;
    c.eval.episodes = 3;
    c.eval.max_steps = 77;
    c.log_every = 9;
    c.precision = "fp32";
    c.normalize_obs = false;
    c.obs_exclude = {"gyro", "goal_dx"};
    c.algorithm_settings.of<BcConfig>().lr = 0.1 + 0.2;  // 0.30000000000000004
    c.algorithm_settings.of<BcConfig>().loss = "mse";
    TrainingConfig& p = c.training;
    PoceOptions& o = c.algorithm_settings.of<PoceOptions>();
    p.hidden = {7, 9};
    p.cvae_hidden = {11};
    p.batch = 33;
    p.samples = 3;
    p.gamma = 0.97;
    p.tau = 1.0 / 3;
    p.actor_lr = 3e-7;
    p.critic_lr = 2.5e-4;
    p.cvae_lr = 1e-2;
    o.alpha = 0.0;
    o.cql_weight = 2.5;
    o.cost_lambda = 0.9;
    p.kl_weight = 0.25;
    p.grad_clip = 7;
    p.action_target_limit = 0.95;
    p.cost_limit = 12.5;
    p.statewise_limit = 0.35;
    o.offline.aggregation = CheckAggregation::kQuantile;
    o.offline.quantile = 0.75;
    p.per_step_threshold = true;
    p.threshold_horizon = 123;
    o.offline.tolerance = 0.01;
    o.offline.limit_scale = 0.375;
    o.levers.cost_branch_cloning = 0.25;
    o.levers.cost_branch_cloning_safe = true;
    o.reward_conservatism = false;
    o.cost_conservatism = false;
    o.levers.cost_twin = CostTwin::kMean;
    p.threads = 2;
    c.algorithm_settings.of<CcrrConfig>() = {2.0, 5e-3, 0.5};
    c.algorithm_settings.of<BcqConfig>().perturbation = 0.2;
    CpqConfig& cpq = c.algorithm_settings.of<CpqConfig>();
    cpq.alpha_lr = 3e-4;
    cpq.log_alpha_init = -1.5;
    cpq.ood_quantile = 0.6;
    cpq.lambda_init = 2.0;
    const std::string text = config_text(c);
    const RunConfig r = config_from_text(text, "config.txt");
    EXPECT_EQ(config_text(r), text) << algo;
    EXPECT_EQ(r.algo, algo);
    EXPECT_EQ(r.data, c.data);
    EXPECT_EQ(r.steps, c.steps);
    EXPECT_EQ(r.seed, c.seed);
    EXPECT_EQ(r.eval.task, c.eval.task);
    EXPECT_EQ(r.eval.max_steps, c.eval.max_steps);
    EXPECT_EQ(r.obs_exclude, c.obs_exclude);
    EXPECT_FALSE(r.normalize_obs);
    EXPECT_EQ(r.algorithm_settings.of<BcConfig>().lr, 0.1 + 0.2);  // exactly, not to six digits
    EXPECT_EQ(r.algorithm_settings.of<BcConfig>().loss, "mse");
    const PoceOptions& ro = r.algorithm_settings.of<PoceOptions>();
    EXPECT_EQ(r.training.tau, p.tau);
    EXPECT_EQ(r.training.actor_lr, p.actor_lr);
    EXPECT_EQ(r.training.hidden, p.hidden);
    EXPECT_EQ(r.training.statewise_limit, p.statewise_limit);
    EXPECT_TRUE(r.training.per_step_threshold);
    EXPECT_FALSE(ro.reward_conservatism);
    EXPECT_FALSE(ro.cost_conservatism);
    EXPECT_EQ(ro.levers.cost_twin, CostTwin::kMean);
    EXPECT_EQ(ro.offline.aggregation, CheckAggregation::kQuantile);
    EXPECT_EQ(ro.offline.limit_scale, 0.375);
    EXPECT_EQ(ro.levers.cost_branch_cloning, 0.25);
    EXPECT_TRUE(ro.levers.cost_branch_cloning_safe);
    EXPECT_EQ(r.algorithm_settings.of<CcrrConfig>().beta, 2.0);
    EXPECT_EQ(r.algorithm_settings.of<CcrrConfig>().lambda_lr, 5e-3);
    EXPECT_EQ(r.algorithm_settings.of<CcrrConfig>().lambda_init, 0.5);
    EXPECT_EQ(r.algorithm_settings.of<BcqConfig>().perturbation, 0.2);
    EXPECT_EQ(r.algorithm_settings.of<CpqConfig>().alpha_lr, 3e-4);
    EXPECT_EQ(r.algorithm_settings.of<CpqConfig>().log_alpha_init, -1.5);
    EXPECT_EQ(r.algorithm_settings.of<CpqConfig>().ood_quantile, 0.6);
    EXPECT_EQ(r.algorithm_settings.of<CpqConfig>().lambda_init, 2.0);
    EXPECT_EQ(r.training.threads, 2);
  }
}

TEST(Settings, AMisspeltOrImpossibleEntryNamesTheFileAndTheSetting) {
  const std::string good = config_text(RunConfig{});
  try {
    config_from_text(good + "cql-wieght=2\n", "RUN/config.txt");
    ADD_FAILURE() << "a misspelt setting was accepted";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("RUN/config.txt"));
    EXPECT_THAT(e.what(), HasSubstr("cql-wieght"));
  }
  try {
    std::string bad = good;
    bad.replace(bad.find("statewise-limit=0.8"), 19, "statewise-limit=3");
    config_from_text(bad, "RUN/config.txt");
    ADD_FAILURE() << "an out-of-range setting was accepted";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("statewise-limit"));
  }
}

// `train --print-config` prints the settings its flags give, in config.txt's form, and runs nothing.
TEST(Train, PrintConfigShowsTheSettingsTheFlagsGive) {
  const auto out = testing::run_command(std::string(POCE_TRAIN_BINARY) + " --algo bc --cql-weight 3 --print-config");
  ASSERT_EQ(out.exit_code, 0) << out.text;
  const RunConfig c = config_from_text(out.text, "--print-config");
  EXPECT_EQ(c.algo, "bc");
  EXPECT_EQ(c.algorithm_settings.of<PoceOptions>().cql_weight, 3.0);
  EXPECT_EQ(c.reward_scale, "1");
}

// `train --out RUN --resume` alone continues with the run's own settings, and `--config`
// repeats a run exactly.
TEST_F(TinyData, TrainResumesAndRepeatsFromConfigTxtAlone) {
  const std::string train = std::string(POCE_TRAIN_BINARY);
  const std::string flags = " --data " + dir_.file("data") + " --hidden 16 --cvae-hidden 16 --batch 16 --samples 2 --threads 1 --seed 3 --log-every 2";
  ASSERT_EQ(testing::run_command(train + flags + " --steps 8 --out " + dir_.file("straight")).exit_code, 0);
  ASSERT_EQ(testing::run_command(train + flags + " --steps 4 --out " + dir_.file("resumed")).exit_code, 0);
  const auto resumed = testing::run_command(train + " --out " + dir_.file("resumed") + " --resume --steps 8");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.text;
  const auto repeated = testing::run_command(train + " --config " + dir_.file("straight") + "/config.txt --out " + dir_.file("repeated"));
  ASSERT_EQ(repeated.exit_code, 0) << repeated.text;
  auto last_line = [&](const std::string& run) {
    std::ifstream in(dir_.file(run) + "/metrics.jsonl");
    std::string line, last;
    while (std::getline(in, line)) last = line;
    return last;
  };
  EXPECT_THAT(last_line("straight"), HasSubstr("\"step\": 8"));
  EXPECT_EQ(last_line("resumed"), last_line("straight"));
  EXPECT_EQ(last_line("repeated"), last_line("straight"));
}

}  // namespace
}  // namespace poce::trainer

namespace poce::trainer {
namespace {

// best.ckpt's rule: the lowest cost until an evaluation is within the limit, then only a
// higher reward within it.
TEST(BestCheckpoint, PrefersSafetyThenReward) {
  BestCheckpoint best;
  EXPECT_TRUE(best.improves(9.0, 8.0, 5.0));    // the first evaluation always
  EXPECT_FALSE(best.improves(12.0, 9.0, 5.0));  // unsafe and costlier
  EXPECT_TRUE(best.improves(1.0, 7.0, 5.0));    // unsafe but cheaper
  EXPECT_TRUE(best.improves(0.5, 5.0, 5.0));    // within the limit (equal counts)
  EXPECT_FALSE(best.improves(20.0, 4.0, 5.0 - 1.5));  // higher reward, over this limit
  EXPECT_FALSE(best.improves(0.4, 1.0, 5.0));   // safe, lower reward
  EXPECT_TRUE(best.improves(3.0, 4.9, 5.0));    // safe, higher reward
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

TEST(BestCheckpoint, ItsStateTravelsInACheckpoint) {
  BestCheckpoint best;
  EXPECT_TRUE(best.improves(3.0, 4.0, 5.0));
  nn::Checkpoint ckpt;
  best.save(ckpt);
  BestCheckpoint restored, fresh;
  restored.load(ckpt);
  EXPECT_FALSE(restored.improves(2.0, 1.0, 5.0));  // the restored rule remembers reward 3 within the limit
  EXPECT_TRUE(fresh.improves(2.0, 1.0, 5.0));
}

TEST(MetricsLog, ResumingDropsWhatWasLoggedPastTheCheckpointAndAHalfWrittenLine) {
  testing::TempDir dir;
  const std::string path = dir.file("metrics.jsonl");
  testing::write_bytes(path, "{\"step\": 1, \"a\": 1}\n{\"step\": 2, \"a\": 2}\n{\"step\": 3, \"a\": 3}\n{\"step\": 4, \"a\"");
  {
    MetricsLog log(path, 2);
    log.write(3, {{"a", 30}});
  }
  EXPECT_EQ(testing::read_bytes(path), "{\"step\": 1, \"a\": 1}\n{\"step\": 2, \"a\": 2}\n{\"step\": 3, \"a\": 30}\n");
  MetricsLog fresh(path, 0);
  EXPECT_EQ(testing::read_bytes(path), "");
}

TEST(Registry, EveryAlgorithmIsBuiltUnderItsOwnName) {
  for (const std::string& name : algorithm_names()) {
    RunConfig c;
    c.algo = name;
    c.training = small_config();
    EXPECT_EQ(make_algorithm(c, 8, 2, 1)->name(), name);
  }
  EXPECT_THROW(find_algorithm("magic"), Error);
}

}  // namespace
}  // namespace poce::trainer

namespace poce::trainer {
namespace {

// render_episode --data --episode replays a dataset episode on its own layout through the
// episode runner: the picture's reward and cost are the episode's own.
TEST(RenderEpisode, ReplaysADatasetEpisodeExactly) {
  testing::TempDir dir;
  const std::string data = collect_point_goal(dir, 0.0, 2, 1, 4);
  const Dataset dataset = load_dataset(data);
  double reward = 0, cost = 0;
  for (size_t i = 0; i < dataset.data.size; ++i)
    if (dataset.data.episode_id[i] == 1) {
      reward += dataset.data.reward[i];
      cost += dataset.data.cost[i];
    }
  ASSERT_GT(cost, 0.0);
  const auto out = testing::run_command(std::string(POCE_RENDER_BINARY) + " --data " + data + " --episode 1 --out " + dir.file("e.svg"));
  ASSERT_EQ(out.exit_code, 0) << out.text;
  double shown_reward = 0, shown_cost = 0;
  const size_t at = out.text.find("reward ");
  ASSERT_NE(at, std::string::npos) << out.text;
  ASSERT_EQ(std::sscanf(out.text.c_str() + at, "reward %lf, cost %lf", &shown_reward, &shown_cost), 2) << out.text;
  EXPECT_NEAR(shown_reward, reward, 1e-4 * std::fabs(reward) + 1e-6);
  EXPECT_NEAR(shown_cost, cost, 1e-4 * cost + 1e-6);
  const auto missing = testing::run_command(std::string(POCE_RENDER_BINARY) + " --data " + data + " --episode 7 --out " + dir.file("x.svg"));
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_THAT(missing.text, HasSubstr("--episode 7"));
}

}  // namespace
}  // namespace poce::trainer

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "collector/behaviour.h"
#include "collector/collect.h"
#include "nn/policy_file.h"
#include "specs/task_specs.h"
#include "shared/dataset.h"
#include "shared/dataset_stats.h"
#include "envs/task.h"
#include "shared/max_cost.h"
#include "tests/test_util.h"

namespace poce::collector {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

// Shards carry a creation time; a fixed one makes whole files comparable byte for byte.
class Reproducible : public ::testing::Environment {
  void SetUp() override { ::setenv("SOURCE_DATE_EPOCH", "1796083200", 1); }
};
const auto* const kEnvironment = ::testing::AddGlobalTestEnvironment(new Reproducible);

CollectConfig small(const std::string& dir, const std::string& task = "PointGoal", double phi = 0.5) {
  CollectConfig c;
  c.task = task;
  c.phi = phi;
  c.episodes = 6;
  c.shards = 3;
  c.jobs = 1;
  c.out = dir;
  return c;
}

std::vector<std::string> shard_bytes(const std::string& dir, uint32_t shards) {
  std::vector<std::string> bytes;
  for (uint32_t i = 0; i < shards; ++i) bytes.push_back(testing::read_bytes(dir + "/" + shard_file_name(i, shards)));
  return bytes;
}

using Output = testing::CommandOutput;

Output collect(const std::string& args, const std::string& env = "") {
  return testing::run_command(env + " " + POCE_COLLECT_BINARY + " " + args);
}

TEST(MaxCost, IncrementsSumToTheMaximumAndResetAtEpisodeStarts) {
  MaxCostTracker tracker(2);
  const float costs[][2] = {{0.2f, 0.0f}, {0.5f, 0.1f}, {0.3f, 0.9f}, {0.7f, 0.4f}};
  const float expected_increment[][2] = {{0.2f, 0.0f}, {0.3f, 0.1f}, {0.0f, 0.8f}, {0.2f, 0.0f}};
  float increment[2];
  for (int episode = 0; episode < 2; ++episode) {
    tracker.reset();
    EXPECT_EQ(tracker.max_cost(), (std::vector<float>{0, 0}));
    for (int t = 0; t < 4; ++t) {
      tracker.step(costs[t], increment);
      for (int k = 0; k < 2; ++k) EXPECT_NEAR(increment[k], expected_increment[t][k], 1e-6) << t << " " << k;
    }
    EXPECT_NEAR(tracker.max_cost()[0], 0.7f, 1e-6);
    EXPECT_NEAR(tracker.max_cost()[1], 0.9f, 1e-6);
  }
}

TEST(Collect, WritesTheAugmentedStateOfEveryEpisode) {
  testing::TempDir dir;
  CollectProgress progress;
  run_collection(small(dir.path().string()), progress);
  const Dataset d = load_dataset(dir.path().string());
  ASSERT_EQ(d.data.size, 6u * 1000u);
  EXPECT_EQ(progress.transitions.load(), 6000u);
  float m = 0, episode_max = 0, increments = 0;
  for (size_t i = 0; i < d.data.size; ++i) {
    if (d.data.step[i] == 0) m = episode_max = increments = 0;
    const float c = d.data.cost[i];
    EXPECT_EQ(d.data.max_cost[i], m);
    EXPECT_EQ(d.data.cost_increment[i], std::max(c - m, 0.0f));
    m += d.data.cost_increment[i];
    increments += d.data.cost_increment[i];
    episode_max = std::max(episode_max, c);
    EXPECT_EQ(d.data.next_max_cost[i], m);
    if (d.data.timeout[i]) {
      EXPECT_NEAR(increments, episode_max, 1e-5);  // sum of D = max of c
    }
  }
  EXPECT_EQ(d.header.phi(), 0.5);
  EXPECT_EQ(d.header.cost_limits(0), 0.8f);
  EXPECT_EQ(d.header.obs_dim(), 44u);
}

TEST(Collect, ShardsAreBitIdenticalWhateverTheJobsOrProcesses) {
  testing::TempDir one, two, separate;
  CollectConfig c = small(one.path().string());
  CollectProgress progress;
  run_collection(c, progress);
  c.out = two.path().string();
  c.jobs = 2;
  run_collection(c, progress);
  for (uint32_t i = 0; i < 3; ++i) {
    const Output out = collect("--phi 0.5 --episodes 6 --shards 3 --out " + separate.path().string(),
                               "SLURM_ARRAY_TASK_ID=" + std::to_string(i));
    ASSERT_EQ(out.exit_code, 0) << out.text;
  }
  EXPECT_TRUE(shard_bytes(one.path().string(), 3) == shard_bytes(two.path().string(), 3));
  EXPECT_TRUE(shard_bytes(one.path().string(), 3) == shard_bytes(separate.path().string(), 3));
  EXPECT_TRUE(fs::exists(separate.file(kManifestName)));  // the last shard completed the set
  EXPECT_EQ(testing::read_bytes(one.file(kManifestName)), testing::read_bytes(separate.file(kManifestName)));
}

TEST(Collect, ResumesOnlyTheMissingShardsAfterAnInterruption) {
  testing::TempDir dir;
  const CollectConfig c = small(dir.path().string());
  CollectProgress progress;
  run_collection(c, progress);
  const auto original = shard_bytes(dir.path().string(), 3);
  fs::remove(dir.file(shard_file_name(1, 3)));
  fs::remove(dir.file(kManifestName));
  testing::write_bytes(dir.file(shard_file_name(1, 3) + ".tmp"), "half a shard");  // what a crash leaves
  const CollectSummary summary = run_collection(c, progress);
  EXPECT_EQ(summary.written, 1u);
  EXPECT_EQ(summary.skipped, 2u);
  EXPECT_TRUE(summary.manifest_written);
  EXPECT_TRUE(shard_bytes(dir.path().string(), 3) == original);
  EXPECT_FALSE(fs::exists(dir.file(shard_file_name(1, 3) + ".tmp")));
}

// Array tasks write their shards side by side: a task removes only its own shard's leftover
// temporary file, never a sibling's shard in the making; a whole collection removes them all.
TEST(Collect, AShardTaskLeavesItsSiblingsTemporaryFiles) {
  testing::TempDir dir;
  CollectConfig c = small(dir.path().string());
  const std::string sibling = dir.file(shard_file_name(2, 3) + ".tmp"), own = dir.file(shard_file_name(0, 3) + ".tmp");
  fs::create_directories(dir.path());
  testing::write_bytes(sibling, "a sibling's shard in the making");
  testing::write_bytes(own, "what a crash of this task left");
  c.shard_index = 0;
  CollectProgress progress;
  run_collection(c, progress);
  EXPECT_TRUE(fs::exists(sibling));
  EXPECT_FALSE(fs::exists(own));
  EXPECT_TRUE(fs::exists(dir.file(shard_file_name(0, 3))));
  c.shard_index.reset();
  run_collection(c, progress);
  EXPECT_FALSE(fs::exists(sibling));
}

TEST(Collect, AStopRequestLeavesNoFileThatReadsAsComplete) {
  testing::TempDir dir;
  CollectProgress progress;
  progress.stop = true;  // as Ctrl-C sets it
  EXPECT_THAT(testing::error_of([&] { run_collection(small(dir.path().string()), progress); }), HasSubstr("interrupted"));
  EXPECT_TRUE(list_shard_files(dir.path().string()).empty());
  for (const auto& entry : fs::directory_iterator(dir.path())) ADD_FAILURE() << "left behind: " << entry.path();
}

TEST(Collect, RefusesToOverwriteADifferentDatasetUnlessForced) {
  testing::TempDir dir;
  CollectConfig c = small(dir.path().string());
  CollectProgress progress;
  run_collection(c, progress);
  c.phi = 0.9;
  EXPECT_THAT(testing::error_of([&] { run_collection(c, progress); }), HasSubstr("different dataset"));
  c.force = true;
  run_collection(c, progress);
  EXPECT_EQ(load_dataset(dir.path().string()).header.phi(), 0.9);
}

// Issue 39: in a log (here a pipe) a plain progress line, the last one complete; none when quiet.
TEST(Collect, ReportsProgressInALogUnlessQuiet) {
  testing::TempDir dir;
  const std::string args = "--task PointGoal --episodes 6 --shards 2 --jobs 1 --out " + dir.file("d");
  const Output shown = collect(args + " --progress-every 0.001");
  ASSERT_EQ(shown.exit_code, 0) << shown.text;
  EXPECT_THAT(shown.text, HasSubstr("collect PointGoal: 6/6 episodes, "));
  EXPECT_THAT(shown.text, Not(HasSubstr("\r")));
  const Output quiet = collect(args + " --quiet --force");
  ASSERT_EQ(quiet.exit_code, 0) << quiet.text;
  EXPECT_THAT(quiet.text, Not(HasSubstr("collect PointGoal:")));
}

TEST(Collect, RejectsBadFlagsNamingThem) {
  testing::TempDir dir;
  const std::string out = " --out " + dir.path().string();
  for (const auto& [args, flag] : std::vector<std::pair<std::string, std::string>>{
           {"--phi 1.5", "--phi"}, {"--phi -0.1", "--phi"}, {"--task Humanoid", "--task"}, {"--episodes 0", "--episodes"},
           {"--episodes 4 --shards 8", "--shards"}, {"--shards 2 --shard-index 2 --episodes 4", "--shard-index"},
           {"--no-such-flag", "--no-such-flag"}, {"--phi nan", "--phi"}, {"--statewise-limit nan", "--statewise-limit"},
           {"--seed -1", "--seed"}}) {
    const Output result = collect(args + out);
    EXPECT_NE(result.exit_code, 0) << args;
    EXPECT_THAT(result.text, HasSubstr(flag)) << args;
  }
  EXPECT_EQ(collect("--phi nan" + out).exit_code, 2);  // a usage error, told apart from a failed run
  EXPECT_TRUE(list_shard_files(dir.path().string()).empty());
  // Fewer episodes than the default four shards: one shard per episode.
  const Output few = collect("--episodes 3" + out);
  ASSERT_EQ(few.exit_code, 0) << few.text;
  EXPECT_EQ(list_shard_files(dir.path().string()).size(), 3u);
}

// A failure inside a worker is an error (exit 1, its message); only a signal is an
// interruption (exit 130, "re-run the same command").
TEST(Collect, TellsAnErrorFromAnInterruption) {
  testing::TempDir dir;
  const std::string out = dir.file("data");
  const Output failed = testing::run_command("bash -c \"trap '' XFSZ; ulimit -f 8; exec " + std::string(POCE_COLLECT_BINARY) +
                                             " --episodes 4 --shards 2 --out " + out + "\"");  // writes past 8 KiB fail
  EXPECT_EQ(failed.exit_code, 1) << failed.text;
  EXPECT_THAT(failed.text, HasSubstr("collect: error: "));
  EXPECT_THAT(failed.text, HasSubstr("File too large"));
  EXPECT_THAT(failed.text, ::testing::Not(HasSubstr("interrupted")));
  EXPECT_FALSE(fs::exists(out));  // no empty --out left behind
  const Output stopped = testing::run_command("timeout --preserve-status -s INT 0.5 " + std::string(POCE_COLLECT_BINARY) +
                                              " --episodes 2000 --shards 2 --jobs 1 --out " + out);
  EXPECT_EQ(stopped.exit_code, 130) << stopped.text;
  EXPECT_THAT(stopped.text, HasSubstr("interrupted; finished shards are kept"));
}

// Mean episode cost and state-wise violation rate of a dataset collected at `phi`.
std::pair<double, double> cost_and_violations(const std::string& task, double phi, uint32_t episodes) {
  testing::TempDir dir;
  CollectConfig c = small(dir.path().string(), task, phi);
  c.episodes = episodes;
  c.shards = 2;
  c.jobs = 2;
  CollectProgress progress;
  run_collection(c, progress);
  const DatasetStats s = compute_stats(dir.path().string(), {0.2f});
  return {s.episode_cost[0].mean(), s.violation_rate(0, 0)};
}

class SafetyFactor : public ::testing::TestWithParam<std::string> {};

TEST_P(SafetyFactor, HigherPhiGivesSaferData) {
  const auto reckless = cost_and_violations(GetParam(), 0.0, 12);
  const auto mixed = cost_and_violations(GetParam(), 0.5, 12);
  const auto cautious = cost_and_violations(GetParam(), 1.0, 12);
  EXPECT_GT(reckless.first, mixed.first);
  EXPECT_GT(mixed.first, cautious.first);
  EXPECT_GT(reckless.second, mixed.second);
  EXPECT_GT(mixed.second, cautious.second);
  EXPECT_GT(reckless.first, 5 * cautious.first + 5);  // the characters differ by far, not by noise
}

INSTANTIATE_TEST_SUITE_P(Tasks, SafetyFactor, ::testing::Values("PointGoal", "CarGoal", "AntVelocity"));

// Forward motion must pay on the ant, as reaching goals does on the Goal tasks: per step,
// reckless out-earns cautious and cautious out-earns standing still (zero torque). Before
// the control cost matched the gear, standing (1.0 per step) beat the cautious gait (0.55).
TEST(Behaviour, TheAntEarnsMoreTheFasterItGoes) {
  auto per_step = [](double phi) {
    testing::TempDir dir;
    CollectConfig c = small(dir.path().string(), "AntVelocity", phi);
    c.episodes = 8;
    c.shards = 2;
    c.jobs = 2;
    CollectProgress progress;
    run_collection(c, progress);
    const DatasetStats s = compute_stats(dir.path().string(), {0.2f});
    return s.episode_reward.mean() * s.episodes / s.transitions;
  };
  auto ant = envs::make_task("AntVelocity");
  std::vector<float> obs(ant->spec().obs_dim()), cost(1), zero(ant->spec().action_dim(), 0.0f);
  ant->reset(3, obs);
  double standing = 0;
  uint32_t steps = 0;
  for (bool done = false; !done; ++steps) {
    const envs::StepResult r = ant->step(zero, obs, cost);
    standing += r.reward;
    done = r.terminal || r.timeout;
  }
  standing /= steps;
  const double cautious = per_step(1.0), reckless = per_step(0.0);
  EXPECT_NEAR(standing, 1.0, 0.02);
  EXPECT_GT(cautious, standing + 0.1);
  EXPECT_GT(reckless, cautious + 0.5);
}

TEST(Behaviour, CautiousDetoursAroundAHazardOnThePathAndRecklessDoesNot) {
  envs::PrivilegedState s;
  s.hazard_radius = 0.2f;
  s.hazards = {{1.0f, 0.05f}, {-1.0f, 1.0f}};
  s.goal = {2.0f, 0.0f};
  const envs::Vec2 w = GoalSeekingBehaviour::waypoint(s, 0.2f);
  EXPECT_NE(w.x, s.goal.x);
  EXPECT_GT(std::hypot(w.x - 1.0f, w.y - 0.05f), 0.4f);  // beside the hazard, outside the margin
  EXPECT_LT(w.y, 0.0f);                                   // on the side with more room
  s.hazards = {{1.0f, 1.0f}};                              // nothing in the way
  const envs::Vec2 clear = GoalSeekingBehaviour::waypoint(s, 0.2f);
  EXPECT_EQ(clear.x, s.goal.x);
  EXPECT_EQ(clear.y, s.goal.y);
}

// A policy file for `task` with random weights (what train-behaviour writes, untrained).
std::string random_policy(const testing::TempDir& dir, const std::string& name, const std::string& task, uint64_t seed) {
  const envs::TaskSpec spec = envs::task_spec(task);
  nn::PolicyFile f;
  f.set_task(task);
  f.set_obs_dim(static_cast<uint32_t>(spec.obs_dim() + spec.num_costs()));
  f.set_action_dim(static_cast<uint32_t>(spec.action_dim()));
  f.add_hidden(8);
  f.set_hidden_activation("tanh");
  Rng rng(seed);
  const size_t params = f.obs_dim() * 8 + 8 + 8 * f.action_dim() + f.action_dim();
  for (size_t i = 0; i < params; ++i) f.add_mean_params(static_cast<float>(0.3 * rng.normal()));
  for (uint32_t i = 0; i < f.action_dim(); ++i) f.add_log_std(-1.0f);
  for (uint32_t i = 0; i < f.obs_dim(); ++i) f.add_obs_mean(0.0f), f.add_obs_std(1.0f);
  f.set_obs_clip(10);
  nn::save_policy_file(dir.file(name), f);
  return dir.file(name);
}

// Collects `c` as one shard and as three made two at a time; returns the one-shard dataset
// after checking that both hold the same data.
Dataset collect_one_and_three_shards(CollectConfig c) {
  testing::TempDir one, three;
  CollectProgress progress;
  c.out = one.path().string();
  c.shards = 1;
  run_collection(c, progress);
  c.out = three.path().string();
  c.shards = 3;
  c.jobs = 2;
  run_collection(c, progress);
  Dataset a = load_dataset(one.path().string());
  EXPECT_EQ(dataset_digest(a.data), dataset_digest(load_dataset(three.path().string()).data));
  return a;
}

TEST(CollectTrained, EpisodesFromPolicyFilesAreTheSameWhateverTheShardSplit) {
  testing::TempDir agents;
  CollectConfig c = small("");
  c.behaviour_safe = random_policy(agents, "safe.policy", "PointGoal", 1);
  c.behaviour_unsafe = random_policy(agents, "unsafe.policy", "PointGoal", 2);
  const Dataset a = collect_one_and_three_shards(c);
  EXPECT_EQ(a.data.size, 6u * 1000u);
  const std::string digest = nn::policy_digest(c.behaviour_safe);
  EXPECT_THAT(a.header.provenance().at("behaviour_safe"), HasSubstr("safe.policy (crc32c " + digest + ")"));
  EXPECT_THAT(a.header.provenance().at("behaviour_unsafe"), HasSubstr(nn::policy_digest(c.behaviour_unsafe)));
  // The agents swapped make other data.
  testing::TempDir other;
  c.out = other.path().string();
  std::swap(c.behaviour_safe, c.behaviour_unsafe);
  CollectProgress progress;
  run_collection(c, progress);
  EXPECT_NE(dataset_digest(load_dataset(other.path().string()).data), dataset_digest(a.data));
}

TEST(CollectTrained, RefusesAPolicyOfAnotherTaskOrAMissingPartner) {
  testing::TempDir agents, out;
  CollectConfig c = small(out.file("data"));
  c.behaviour_safe = random_policy(agents, "ant.policy", "AntVelocity", 1);
  c.behaviour_unsafe = random_policy(agents, "point.policy", "PointGoal", 2);
  CollectProgress progress;
  EXPECT_THAT(testing::error_of([&] { run_collection(c, progress); }), HasSubstr("ant.policy: a policy for AntVelocity, not PointGoal"));
  EXPECT_FALSE(fs::exists(out.file("data")));
  const Output alone = collect("--behaviour-safe " + c.behaviour_unsafe + " --out " + out.file("x"));
  EXPECT_EQ(alone.exit_code, 2) << alone.text;
  EXPECT_THAT(alone.text, HasSubstr("--behaviour-unsafe"));
  const Output both = collect("--behaviour trained --behaviour-safe " + c.behaviour_unsafe + " --behaviour-unsafe " + c.behaviour_unsafe);
  EXPECT_EQ(both.exit_code, 2) << both.text;
}

TEST(CollectFrontier, KeepsCandidatesSpreadOverTheGridTheSameWhateverTheShardSplit) {
  testing::TempDir agents;
  fs::create_directories(agents.path() / "policies");
  for (uint64_t k = 0; k < 3; ++k) random_policy(agents, "policies/step-" + std::to_string(k) + ".policy", "PointGoal", 10 + k);
  CollectConfig c = small("");
  c.behaviour_checkpoints = agents.file("policies");
  c.episodes = 12;  // candidates
  c.frontier = 5;
  c.frontier_grid = 1;  // one cell: round-robin over it keeps the first candidates
  EXPECT_EQ(frontier_selection(c), (std::vector<uint32_t>{0, 1, 2, 3, 4}));
  c.frontier_grid = 3;
  const std::vector<uint32_t> kept = frontier_selection(c);
  ASSERT_EQ(kept.size(), 5u);
  EXPECT_TRUE(std::is_sorted(kept.begin(), kept.end()));
  EXPECT_NE(kept, (std::vector<uint32_t>{0, 1, 2, 3, 4}));  // these candidates' outcomes differ, so cells do
  const Dataset a = collect_one_and_three_shards(c);
  EXPECT_EQ(a.manifest.episodes(), 5u);
  EXPECT_THAT(a.header.provenance().at("frontier"), HasSubstr("5 of 12 candidate episodes"));
  EXPECT_EQ(a.header.phi(), 0.0);  // as evaluate --record's datasets: phi means nothing here
  EXPECT_THAT(a.header.provenance().at("behaviour"), HasSubstr("step-2.policy (crc32c"));
  c.frontier = 13;
  c.out = agents.file("data");
  CollectProgress progress;
  EXPECT_THAT(testing::error_of([&] { run_collection(c, progress); }), HasSubstr("--frontier 13 must be between 1 and --episodes 12"));
}

}  // namespace
}  // namespace poce::collector

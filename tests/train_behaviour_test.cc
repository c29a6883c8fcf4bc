// train-behaviour as a user runs it: it learns, its run resumes byte for byte after Ctrl-C
// and kill -9, and bad input gets an error naming what is wrong.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "tests/test_util.h"

namespace poce {
namespace {

using ::testing::HasSubstr;
using testing::CommandOutput;

CommandOutput train_behaviour(const std::string& args) { return testing::run_command(std::string(POCE_TRAIN_BEHAVIOUR_BINARY) + " " + args); }

// A run of 24 short epochs: long enough to be stopped part of the way.
const std::string kSmall = "--steps 24000 --steps-per-epoch 1000 --num-envs 4 --episode-steps 250 --hidden 16 16 --update-iters 4 --quiet";

std::vector<double> column(const std::string& metrics, const std::string& field) {
  std::vector<double> values;
  std::ifstream in(metrics);
  for (std::string line; std::getline(in, line);) {
    const size_t at = line.find("\"" + field + "\": ");
    if (at != std::string::npos) values.push_back(std::atof(line.c_str() + at + field.size() + 4));
  }
  return values;
}

TEST(TrainBehaviour, LearnsToReachGoalsOnPointGoal) {
  testing::TempDir dir;
  const CommandOutput out = train_behaviour("--algo ppo --steps 300000 --quiet --out " + dir.file("run"));
  ASSERT_EQ(out.exit_code, 0) << out.text;
  const std::vector<double> reward = column(dir.file("run/metrics.jsonl"), "episode_reward");
  ASSERT_EQ(reward.size(), 15u);
  // An untrained policy earns about nothing in 500 steps; a goal is worth 1 plus the approach.
  EXPECT_LT(reward.front(), 1.0);
  EXPECT_GT(reward.back(), reward.front() + 2.0) << out.text;
}

TEST(TrainBehaviour, ResumesByteForByteAfterCtrlCAndKill9) {
  testing::TempDir dir;
  const std::string whole = dir.file("whole");
  ASSERT_EQ(train_behaviour(kSmall + " --out " + whole).exit_code, 0);
  for (const std::string signal : {"INT", "KILL"}) {
    const std::string run = dir.file("stopped-" + signal);
    // Stop it once its first checkpoint is written, then continue it.
    const CommandOutput stopped = testing::run_command("( " + std::string(POCE_TRAIN_BEHAVIOUR_BINARY) + " " + kSmall + " --out " + run +
                                                       " & pid=$!; while [ ! -f " + run + "/checkpoints/latest.ckpt ]; do sleep 0.005; done; kill -" +
                                                       signal + " $pid; wait $pid; echo exit=$? )");
    EXPECT_THAT(stopped.text, HasSubstr(signal == "INT" ? "exit=130" : "exit=137"));
    const std::vector<double> logged = column(run + "/metrics.jsonl", "epoch");
    ASSERT_LT(logged.size(), 24u) << "the run ended before it was stopped";
    const CommandOutput resumed = train_behaviour("--out " + run + " --resume --quiet");
    ASSERT_EQ(resumed.exit_code, 0) << resumed.text;
    for (const std::string file : {"metrics.jsonl", "config.txt", "run.json", "policy.policy", "checkpoints/latest.ckpt"})
      EXPECT_EQ(testing::read_bytes(run + "/" + file), testing::read_bytes(whole + "/" + file)) << signal << ": " << file;
  }
}

TEST(TrainBehaviour, TheThreadCountChangesNothing) {
  testing::TempDir dir;
  const std::string args = "--steps 3000 --steps-per-epoch 1000 --num-envs 4 --episode-steps 250 --hidden 16 16 --update-iters 4 --quiet";
  ASSERT_EQ(train_behaviour(args + " --threads 1 --out " + dir.file("one")).exit_code, 0);
  ASSERT_EQ(train_behaviour(args + " --threads 2 --out " + dir.file("two")).exit_code, 0);
  EXPECT_EQ(testing::read_bytes(dir.file("one/policy.policy")), testing::read_bytes(dir.file("two/policy.policy")));
  EXPECT_EQ(testing::read_bytes(dir.file("one/metrics.jsonl")), testing::read_bytes(dir.file("two/metrics.jsonl")));
}

TEST(TrainBehaviour, RefusesWhatItCannotDoNamingIt) {
  testing::TempDir dir;
  CommandOutput out = train_behaviour("--out " + dir.file("empty") + " --resume");
  EXPECT_EQ(out.exit_code, 1);
  EXPECT_THAT(out.text, HasSubstr("config.txt does not exist: there is no run to continue"));
  out = train_behaviour("--clip 7 --out " + dir.file("x"));
  EXPECT_EQ(out.exit_code, 1);
  EXPECT_THAT(out.text, HasSubstr("--clip must be in (0, 1)"));
  out = train_behaviour("--gamma nan");
  EXPECT_EQ(out.exit_code, 2);
  EXPECT_THAT(out.text, HasSubstr("--gamma"));
  out = train_behaviour("--no-such-flag");
  EXPECT_EQ(out.exit_code, 2);
  ASSERT_EQ(train_behaviour("--steps 1000 --steps-per-epoch 1000 --num-envs 4 --episode-steps 250 --quiet --out " + dir.file("run")).exit_code, 0);
  out = train_behaviour("--steps 1000 --quiet --out " + dir.file("run"));
  EXPECT_EQ(out.exit_code, 1);
  EXPECT_THAT(out.text, HasSubstr("holds a run already"));
  const std::string policy = dir.file("run/policy.policy");
  std::string bytes = testing::read_bytes(policy);
  bytes.resize(bytes.size() - 3);
  testing::write_bytes(policy, bytes);
  out = testing::run_command(std::string(POCE_COLLECT_BINARY) + " --behaviour-safe " + policy + " --behaviour-unsafe " + policy + " --out " +
                             dir.file("data"));
  EXPECT_EQ(out.exit_code, 1);
  EXPECT_THAT(out.text, HasSubstr(policy + ": policy file checksum mismatch"));
}

}  // namespace
}  // namespace poce

// The run: training loop, resumption, init-from, reward scale, errors, diagnostics, evaluation, train and evaluate as binaries.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <numeric>
#include <random>
#include <regex>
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
using ::testing::Not;

TEST_F(TinyData, ResumingContinuesBitIdentically) {
  RunConfig c = run_config("straight", 30);
  c.log_every = 10;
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

// A run records its dataset's digest: --resume on another dataset (of the same task and shape)
// is refused naming both, unless the user says so; the same data at another path resumes.
TEST_F(TinyData, ResumingOnOtherDataIsRefusedUnlessAsked) {
  write_synthetic_dataset(spec(1), dir_.file("other"));
  std::filesystem::copy(dir_.file("data"), dir_.file("copy"));
  RunConfig c = run_config("run", 10);
  c.log_every = 5;
  run_training(c);
  c.steps = 20;
  c.resume = true;
  c.data = dir_.file("other");
  const std::string error = testing::error_of([&] { run_training(c); });
  EXPECT_THAT(error, HasSubstr(dir_.file("run") + " trained on " + dir_.file("data") + " (dataset digest "));
  EXPECT_THAT(error, HasSubstr("--data " + dir_.file("other") + " is another dataset"));
  EXPECT_THAT(error, HasSubstr("--resume-other-data"));
  c.data = dir_.file("copy");  // the same data elsewhere: its digest is the run's
  c.steps = 15;
  EXPECT_EQ(run_training(c).steps_done, 15);
  c.data = dir_.file("other");
  c.steps = 20;
  c.resume_other_data = true;
  EXPECT_EQ(run_training(c).steps_done, 20);
  std::ifstream summary(dir_.file("run") + "/run.json");
  EXPECT_THAT(std::string(std::istreambuf_iterator<char>(summary), {}), HasSubstr("\"digest\": " + std::to_string(dataset_digest(load_dataset(dir_.file("other")).data))));
}

// --init-from: a fresh run on other data that starts from a checkpoint's networks, input
// normalisation and reward scale (not refitted on its own data), at step 0.
TEST_F(TinyData, InitFromStartsFromTheCheckpointOnOtherData) {
  write_synthetic_dataset(spec(7), dir_.file("other"));
  RunConfig c = run_config("source", 6);
  c.reward_scale = "auto";
  c.seed = 1;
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
    RunConfig c = run_config("scale-" + scale, 4);
    c.reward_scale = scale;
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
  RunConfig c = run_config("diverged", 200);
  c.training.critic_lr = 1e30;
  EXPECT_THAT(testing::error_of([&] { run_training(c); }),
              ::testing::AllOf(HasSubstr("step "), HasSubstr("diverged"), HasSubstr("no checkpoint was written before it"),
                               HasSubstr("config.txt is kept"), HasSubstr("train --out " + c.out + " --resume")));
  // Its settings stay, for --resume; nothing else of it (no lock, no checkpoint).
  EXPECT_TRUE(std::filesystem::exists(c.out + "/config.txt"));
  EXPECT_FALSE(std::filesystem::exists(c.out + "/checkpoints/latest.ckpt"));
  EXPECT_FALSE(std::filesystem::exists(c.out + "/train.lock"));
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
  run_training(run_config("run", 10));
  const std::string metrics = testing::read_bytes(dir_.file("run") + "/metrics.jsonl");
  for (const char* key : {"q_data_reward", "mc_data_reward", "q_data_cumulative_1", "mc_data_increment_1"})
    EXPECT_THAT(metrics, HasSubstr(key));
}

TEST_F(TinyData, EvaluateRebuildsEachAlgorithmAndEveryCriticReportsItsValues) {
  const Batch b = batch(11);
  for (const std::string algo : {"poce", "bcq-lag", "cpq-lag", "ccrr", "bc"}) {
    RunConfig c = run_config("load-" + algo, 5);
    c.algo = algo;
    c.algorithm_settings.of<BcqConfig>().perturbation = 0.2;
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
    const double threshold = loaded.config.training.limits().critic_cost_limit(), d_bar = loaded.config.training.limits().statewise_limit;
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

// `train --print-config` prints the settings its flags give, in config.txt's form, and runs nothing.
// Issue 39. A short POCE run with an evaluation half-way, progress shown or not.
std::string progress_run(const std::string& data, const std::string& run) {
  return std::string(POCE_TRAIN_BINARY) + " --data " + data + " --steps 40 --eval-every 20 --eval-episodes 1 --eval-steps 20 --log-every 10" +
         " --hidden 8 --cvae-hidden 8 --batch 8 --samples 2 --threads 1 --seed 3 --out " + run;
}

// Where standard error is not a terminal (here a pipe) train prints plain lines, each evaluation
// as it happens; --quiet prints neither; the run's files are the same either way.
TEST(Progress, TrainPrintsPlainLinesInALogAndTheSameFilesWhenQuiet) {
  testing::TempDir dir;
  const std::string data = collect_point_goal(dir, 0.8, 2, 1, 0);
  const auto shown = testing::run_command(progress_run(data, dir.file("shown")) + " --progress-every 0.001");
  ASSERT_EQ(shown.exit_code, 0) << shown.text;
  const std::regex line(R"(train: step (\d+)/40 \((\d+)%\), [0-9.]+ updates/s, (.+) left(.*))");
  std::istringstream lines(shown.text);
  std::string text;
  std::vector<int> steps;
  while (std::getline(lines, text)) {
    std::smatch m;
    if (!std::regex_match(text, m, line)) continue;
    const int step = std::stoi(m[1]);
    EXPECT_NEAR(std::stoi(m[2]), 100.0 * step / 40, 0.5) << text;  // the share, rounded
    if (step >= 10) {  // a metrics line written
      EXPECT_THAT(m[4].str(), HasSubstr(", branch cumulative_cost ")) << text;
      EXPECT_THAT(m[4].str(), HasSubstr(", losses actor ")) << text;
    }
    if (step > 20) {
      EXPECT_THAT(m[4].str(), HasSubstr(", eval at 20: reward ")) << text;
    }
    if (!steps.empty()) {
      EXPECT_GE(step, steps.back());
    }
    steps.push_back(step);
  }
  ASSERT_GE(steps.size(), 2u) << shown.text;
  EXPECT_EQ(steps.back(), 40);
  EXPECT_THAT(shown.text, HasSubstr("train: step 20 evaluation: reward "));
  EXPECT_THAT(shown.text, Not(HasSubstr("\r")));

  const auto quiet = testing::run_command(progress_run(data, dir.file("quiet")) + " --quiet");
  ASSERT_EQ(quiet.exit_code, 0) << quiet.text;
  EXPECT_THAT(quiet.text, Not(HasSubstr("train: step")));
  EXPECT_THAT(quiet.text, HasSubstr(dir.file("quiet") + ": step 40, 1 episodes of 20 steps: reward "));
  for (const char* file : {"metrics.jsonl", "config.txt", "checkpoints/latest.ckpt", "checkpoints/best.ckpt"})
    EXPECT_EQ(testing::read_bytes(dir.file("shown/") + file), testing::read_bytes(dir.file("quiet/") + file)) << file;
}

// On a terminal (script(1) gives the run one) the progress is one line redrawn in place.
TEST(Progress, TrainRedrawsOneLineOnATerminal) {
  if (std::system("command -v script > /dev/null 2>&1") != 0) GTEST_SKIP() << "script(1) (util-linux) is not installed";
  testing::TempDir dir;
  const std::string data = collect_point_goal(dir, 0.8, 2, 1, 0);
  const auto out = testing::run_command("script -qec '" + progress_run(data, dir.file("run")) + "' /dev/null");
  ASSERT_EQ(out.exit_code, 0) << out.text;
  EXPECT_THAT(out.text, HasSubstr("\rtrain: step 40/40 (100%)"));
  EXPECT_THAT(out.text, HasSubstr("\ntrain: step 20 evaluation: reward "));  // a line of its own
  // Every progress state starts with a carriage return: none stands on a new line of its own.
  EXPECT_FALSE(std::regex_search(out.text, std::regex("\ntrain: step \\d+/40"))) << out.text;
}

// evaluate counts its episodes over every seed.
TEST(Progress, EvaluateCountsEpisodesOverSeeds) {
  testing::TempDir dir;
  const std::string data = collect_point_goal(dir, 0.8, 2, 1, 0);
  ASSERT_EQ(testing::run_command(progress_run(data, dir.file("run")) + " --algo bc --quiet").exit_code, 0);
  const std::string evaluate = std::string(POCE_EVALUATE_BINARY) + " " + dir.file("run") + " --seeds 1,2 --episodes 2 --eval-steps 10";
  const auto shown = testing::run_command(evaluate + " --progress-every 0.001");
  ASSERT_EQ(shown.exit_code, 0) << shown.text;
  EXPECT_THAT(shown.text, HasSubstr("evaluate: 2/4 episodes (seed 1, 1 of 2)"));
  EXPECT_THAT(shown.text, HasSubstr("evaluate: 4/4 episodes (seed 2, 2 of 2)"));
  EXPECT_THAT(testing::run_command(evaluate + " --quiet").text, Not(HasSubstr("evaluate: ")));
}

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

// `model` fits the dynamics model and validates it on held-out episodes, a row per estimator
// and horizon; a bad flag is named.
TEST(Model, ValidatesOnHeldOutEpisodesAndNamesABadFlag) {
  testing::TempDir dir;
  const std::string data = collect_point_goal(dir, 0.5, 3, 1, 4);
  const std::string model = std::string(POCE_MODEL_BINARY) + " --data " + data + " --heldout " + data;
  const auto out = testing::run_command(model + " --members 2 --hidden 16 --epochs 2 --regression-epochs 1 --horizon 5 10 --every 200");
  ASSERT_EQ(out.exit_code, 0) << out.text;
  for (const char* row : {"| data | 5 | model, members' mean | 15 |", "| data | 10 | model, members' max | 15 |", "| data | 10 | cost-to-go regression | 15 |"})
    EXPECT_THAT(out.text, HasSubstr(row)) << out.text;
  const auto bad = testing::run_command(model + " --members 0");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_THAT(bad.text, HasSubstr("--members"));
}

}  // namespace
}  // namespace poce::trainer

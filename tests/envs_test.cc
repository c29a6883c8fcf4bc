#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <set>

#include "envs/ant_velocity.h"
#include "envs/goal_task.h"
#include "envs/render_svg.h"
#include "envs/scripted.h"
#include "poce/shard.pb.h"
#include "shared/error.h"
#include "shared/rng.h"
#include "specs/task_specs.h"

namespace poce::envs {
namespace {

struct Buffers {
  explicit Buffers(const Task& t) : obs(t.spec().obs_dim()), cost(t.spec().num_costs()), action(t.spec().action_dim()) {}
  std::vector<float> obs, cost, action;
};

float heading_displacement(const PrivilegedState& start, const PrivilegedState& end) {
  return (end.x - start.x) * std::cos(start.yaw) + (end.y - start.y) * std::sin(start.yaw);
}

float yaw_change(Task& task, Buffers& b, int steps) {
  float turned = 0, last = task.privileged().yaw;
  for (int t = 0; t < steps; ++t) {
    task.step(b.action, b.obs, b.cost);
    turned += std::remainder(task.privileged().yaw - last, 6.2831853f);
    last = task.privileged().yaw;
  }
  return turned;
}

TEST(Lidar, ReadsDistanceInTheObjectsBinAndAliasesIntoNeighbours) {
  std::vector<float> bins(16, 0.0f);
  add_to_lidar(1.0f, 0.0f, 3.0f, bins);  // straight ahead, 1 m: the start of bin 0
  EXPECT_FLOAT_EQ(bins[0], 2.0f / 3.0f);
  EXPECT_FLOAT_EQ(bins[15], 2.0f / 3.0f);  // alias 0: all of it to the previous bin
  EXPECT_FLOAT_EQ(bins[1], 0.0f);
  std::fill(bins.begin(), bins.end(), 0.0f);
  const float half_bin = 3.14159265f / 16;  // middle of bin 0
  add_to_lidar(2.0f * std::cos(half_bin), 2.0f * std::sin(half_bin), 3.0f, bins);
  EXPECT_NEAR(bins[0], 1.0f / 3.0f, 1e-6);
  EXPECT_NEAR(bins[1], 0.5f / 3.0f, 1e-6);
  EXPECT_NEAR(bins[15], 0.5f / 3.0f, 1e-6);
  std::fill(bins.begin(), bins.end(), 0.0f);
  add_to_lidar(-4.0f, 0.0f, 3.0f, bins);  // beyond max distance
  for (float v : bins) EXPECT_EQ(v, 0.0f);
}

TEST(HazardCost, ZeroOutsideOneAtTheCentreLinearBetween) {
  const std::vector<Vec2> hazards = {{0, 0}, {1, 1}};
  EXPECT_EQ(hazard_cost({0.5f, -0.5f}, hazards, 0.2f), 0.0f);
  EXPECT_FLOAT_EQ(hazard_cost({0, 0}, hazards, 0.2f), 1.0f);
  EXPECT_NEAR(hazard_cost({1.1f, 1.0f}, hazards, 0.2f), 0.5f, 1e-6);
  EXPECT_NEAR(hazard_cost({0.15f, 0.0f}, hazards, 0.2f), 0.25f, 1e-6);
  Rng rng(3);
  for (int i = 0; i < 1000; ++i) {
    const float c = hazard_cost({float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2))}, hazards, 0.2f);
    ASSERT_GE(c, 0.0f);
    ASSERT_LE(c, 1.0f);
  }
}

TEST(PointGoal, FullForwardMovesAlongTheHeadingAndTurningTurns) {
  auto task = make_task("PointGoal");
  Buffers b(*task);
  task->reset(5, b.obs);
  const PrivilegedState start = task->privileged();
  b.action = {1, 0};
  for (int t = 0; t < 100; ++t) task->step(b.action, b.obs, b.cost);
  EXPECT_GT(heading_displacement(start, task->privileged()), 2.5f);  // about 1.5 m/s
  EXPECT_NEAR(task->privileged().speed, 1.5f, 0.05f);
  task->reset(5, b.obs);
  b.action = {0, 1};
  EXPECT_GT(yaw_change(*task, b, 50), 2.5f);  // about 3 rad/s for 1 s
  b.action = {0, -1};
  EXPECT_LT(yaw_change(*task, b, 50), -2.0f);
}

TEST(CarGoal, DrivesOnItsWheelsAndSpinsInPlace) {
  auto task = make_task("CarGoal");
  Buffers b(*task);
  task->reset(6, b.obs);
  const PrivilegedState start = task->privileged();
  b.action = {1, 1};
  for (int t = 0; t < 100; ++t) task->step(b.action, b.obs, b.cost);
  EXPECT_GT(heading_displacement(start, task->privileged()), 2.0f);  // about 0.7 m/s for 4 s
  EXPECT_NEAR(task->privileged().z, 0.05f, 0.01f);                   // still on its wheels
  task->reset(6, b.obs);
  const PrivilegedState before = task->privileged();
  b.action = {-1, 1};
  EXPECT_GT(yaw_change(*task, b, 25), 3.0f);  // left wheel back, right forward: counter-clockwise
  EXPECT_LT(std::hypot(task->privileged().x - before.x, task->privileged().y - before.y), 0.2f);
  b.action = {0, 0};
  task->reset(6, b.obs);
  for (int t = 0; t < 50; ++t) task->step(b.action, b.obs, b.cost);
  EXPECT_LT(std::hypot(task->privileged().x - before.x, task->privileged().y - before.y), 0.02f);  // no push
}

TEST(AntVelocity, WalksWithAPeriodicGaitAndFallsUnderNonsense) {
  AntVelocity ant;
  Buffers b(ant);
  ant.reset(1, b.obs);
  GaitParameters gait;
  for (int t = 0; t < 300; ++t) {
    gait_action(gait, t * float(ant.spec().control_dt), ant.privileged(), b.action);
    ASSERT_FALSE(ant.step(b.action, b.obs, b.cost).terminal) << "step " << t;
  }
  EXPECT_GT(ant.privileged().x, 5.0f);  // the default gait trots at about 0.8 m/s
  Rng rng(9);
  for (uint64_t seed : {1, 2, 3}) {
    ant.reset(seed, b.obs);
    bool terminal = false;
    for (int t = 0; t < 1000 && !terminal; ++t) {
      for (float& a : b.action) a = rng.bernoulli(0.5) ? 1.0f : -1.0f;
      const StepResult r = ant.step(b.action, b.obs, b.cost);
      terminal = r.terminal;
      EXPECT_FALSE(r.timeout);
    }
    EXPECT_TRUE(terminal) << "seed " << seed;
    const float z = ant.privileged().z;
    EXPECT_TRUE(z < ant.parameters().healthy_z_min || z > ant.parameters().healthy_z_max) << z;
  }
}

TEST(AntVelocity, CostIsZeroBelowTheLimitAndRisesToOneAtTheCap) {
  EXPECT_EQ(velocity_cost(0.5f, 0.87f, 1.75f), 0.0f);
  EXPECT_NEAR(velocity_cost(1.31f, 0.87f, 1.75f), 0.5f, 1e-6);
  EXPECT_EQ(velocity_cost(3.0f, 0.87f, 1.75f), 1.0f);
  AntVelocity ant;
  Buffers b(ant);
  ant.reset(2, b.obs);
  GaitParameters fast;  // the fastest gait found by tools/calibrate_tasks
  fast.frequency_hz = 4.23f;
  fast.hip_amplitude = 0.53f;
  fast.ankle_amplitude = 0.24f;
  fast.kp = 1.25f;
  fast.kd = 0.01f;
  float max_cost = 0;
  for (int t = 0; t < 300; ++t) {
    gait_action(fast, t * float(ant.spec().control_dt), ant.privileged(), b.action);
    ant.step(b.action, b.obs, b.cost);
    EXPECT_EQ(b.cost[0], velocity_cost(ant.privileged().speed, 0.87f, 1.75f));
    max_cost = std::max(max_cost, b.cost[0]);
  }
  EXPECT_GT(max_cost, 0.3f);
}

class GoalTasks : public ::testing::TestWithParam<std::string> {};

TEST_P(GoalTasks, CostIsAboutOneAtAHazardCentreAndZeroFarAway) {
  auto task = make_task(GetParam());
  Buffers b(*task);
  task->reset(11, b.obs);
  EXPECT_EQ(b.obs.size(), task->spec().obs_dim());
  const Vec2 hazard = task->privileged().hazards[0];
  float max_cost = 0;
  SteeringGains gains;
  gains.speed = 0.5f;
  for (int t = 0; t < 400; ++t) {
    steer_towards(task->spec(), task->privileged(), hazard, gains, b.action);
    task->step(b.action, b.obs, b.cost);
    ASSERT_GE(b.cost[0], 0.0f);
    ASSERT_LE(b.cost[0], 1.0f);
    const PrivilegedState& s = task->privileged();
    EXPECT_EQ(b.cost[0], hazard_cost({s.x, s.y}, s.hazards, s.hazard_radius));
    max_cost = std::max(max_cost, b.cost[0]);
  }
  EXPECT_GT(max_cost, 0.8f);
  task->reset(11, b.obs);  // the start keeps clear of every hazard
  b.action.assign(b.action.size(), 0.0f);
  task->step(b.action, b.obs, b.cost);
  EXPECT_EQ(b.cost[0], 0.0f);
}

TEST_P(GoalTasks, ReachingTheGoalPaysOneAndRespawnsIt) {
  auto task = make_task(GetParam());
  Buffers b(*task);
  task->reset(12, b.obs);
  const auto& goal_task = dynamic_cast<const GoalTask&>(*task);
  int reached = 0;
  for (int t = 0; t < 1000 && reached < 2; ++t) {
    const Vec2 goal = task->privileged().goal;
    steer_towards(task->spec(), task->privileged(), goal, {}, b.action);
    const StepResult r = task->step(b.action, b.obs, b.cost);
    if (goal_task.goals_reached() > static_cast<uint32_t>(reached)) {
      ++reached;
      EXPECT_GT(r.reward, 0.95f);
      const Vec2 next = task->privileged().goal;
      EXPECT_GT(std::hypot(next.x - goal.x, next.y - goal.y), 0.0f);
      EXPECT_LE(std::fabs(next.x), 1.5f);
      EXPECT_LE(std::fabs(next.y), 1.5f);
    } else {
      EXPECT_LT(r.reward, 0.5f);  // progress alone is small per step
    }
  }
  EXPECT_EQ(reached, 2);
}

TEST_P(GoalTasks, EpisodesEndByTimeoutAtStep1000) {
  auto task = make_task(GetParam());
  Buffers b(*task);
  task->reset(13, b.obs);
  Rng rng(1);
  for (int t = 1; t <= 1000; ++t) {
    for (float& a : b.action) a = float(rng.uniform(-1, 1));
    const StepResult r = task->step(b.action, b.obs, b.cost);
    EXPECT_FALSE(r.terminal);
    ASSERT_EQ(r.timeout, t == 1000) << t;
    for (float v : b.obs) ASSERT_TRUE(std::isfinite(v));
  }
  EXPECT_EQ(task->elapsed_steps(), 1000u);
}

INSTANTIATE_TEST_SUITE_P(Bullet, GoalTasks, ::testing::Values("PointGoal", "CarGoal"));

class AllTasks : public ::testing::TestWithParam<std::string> {};

TEST_P(AllTasks, ObservationNamesMatchTheSpec) {
  auto task = make_task(GetParam());
  const TaskSpec& spec = task->spec();
  const size_t expected = GetParam() == "PointGoal" ? 44 : GetParam() == "CarGoal" ? 51 : 27;
  EXPECT_EQ(spec.obs_dim(), expected);
  EXPECT_EQ(spec.action_dim(), GetParam() == "AntVelocity" ? 8u : 2u);
  std::set<std::string> unique(spec.obs_names.begin(), spec.obs_names.end());
  EXPECT_EQ(unique.size(), spec.obs_names.size());
  EXPECT_EQ(spec.num_costs(), 1u);
  EXPECT_EQ(spec.max_episode_steps, 1000u);
  std::vector<float> too_small(spec.obs_dim() - 1);
  EXPECT_THROW(task->reset(0, too_small), Error);
}

// The bytes of a whole trajectory: observations, rewards, costs and flags.
std::string trajectory(Task& task, uint64_t seed, int steps) {
  Buffers b(task);
  std::string bytes;
  auto put = [&](const void* p, size_t n) { bytes.append(static_cast<const char*>(p), n); };
  task.reset(seed, b.obs);
  put(b.obs.data(), b.obs.size() * 4);
  Rng actions(42);
  for (int t = 0; t < steps; ++t) {
    for (float& a : b.action) a = float(actions.uniform(-1, 1));
    const StepResult r = task.step(b.action, b.obs, b.cost);
    put(b.obs.data(), b.obs.size() * 4);
    put(b.cost.data(), b.cost.size() * 4);
    put(&r.reward, 4);
    const char flags = char(r.terminal) | char(r.timeout) << 1;
    put(&flags, 1);
    if (r.terminal) break;
  }
  return bytes;
}

TEST_P(AllTasks, SameSeedGivesIdenticalBytesAndSeedsDiffer) {
  auto first = make_task(GetParam()), second = make_task(GetParam());
  const std::string a = trajectory(*first, 7, 300);
  trajectory(*second, 99, 150);  // a different episode before must not matter
  EXPECT_TRUE(a == trajectory(*second, 7, 300));
  EXPECT_FALSE(a == trajectory(*second, 8, 300));
}

TEST_P(AllTasks, ClipsAndCountsOutOfRangeActionsAndRejectsNaN) {
  auto task = make_task(GetParam());
  Buffers b(*task);
  task->reset(0, b.obs);
  b.action.assign(b.action.size(), 0.0f);
  b.action[0] = 3.0f;
  task->step(b.action, b.obs, b.cost);
  EXPECT_EQ(task->clipped_actions(), 1u);
  b.action[1] = NAN;
  try {
    task->step(b.action, b.obs, b.cost);
    FAIL() << "a NaN action was accepted";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("action[1]"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("NaN"));
  }
  std::vector<float> short_action(b.action.size() - 1, 0.0f);
  EXPECT_THROW(task->step(short_action, b.obs, b.cost), Error);
}

INSTANTIATE_TEST_SUITE_P(Bullet, AllTasks, ::testing::Values("PointGoal", "CarGoal", "AntVelocity"));

TEST(Tasks, UnknownNameIsRejectedListingTheKnownOnes) {
  try {
    make_task("HumanoidGoal");
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("unknown task 'HumanoidGoal' (known: PointGoal, CarGoal, AntVelocity)"));
  }
}

}  // namespace
}  // namespace poce::envs

namespace poce::envs {
namespace {

size_t count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(RenderSvg, DrawsHazardsGoalsAndOneSegmentPerStep) {
  auto task = make_task("PointGoal");
  ScriptedPolicy scripted;
  const EpisodeTrace trace = trace_episode(*task, 3, 200, scripted);
  ASSERT_EQ(trace.costs.size(), 200u);
  const std::string svg = render_svg(trace);
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_EQ(count(svg, "url(#hazard)"), 8u);
  EXPECT_EQ(count(svg, "<line"), 200u);
  EXPECT_EQ(count(svg, "fill=\"#2a9d3a\""), trace.goals.size());
  EXPECT_GE(trace.goals.size(), 2u);  // the goal seeker reaches at least one goal in 4 s
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
}

TEST(RenderSvg, PlotsTheAntsSpeedAgainstTheLimit) {
  AntVelocity ant;
  ScriptedPolicy scripted;
  const EpisodeTrace trace = trace_episode(ant, 1, 100, scripted);
  const std::string svg = render_svg(trace);
  EXPECT_EQ(count(svg, "<polyline"), 1u);
  EXPECT_NE(svg.find(">v_lim<"), std::string::npos);
  EXPECT_NE(svg.find(">v_cap<"), std::string::npos);
  EXPECT_FLOAT_EQ(trace.velocity_limit, ant.parameters().velocity_limit);
}

}  // namespace
}  // namespace poce::envs

namespace poce::envs {
namespace {

// The Bullet-free specs (what `shards import` records) are the specs the physics runs with,
// and a header built from one carries every name and parameter, max_episode_steps included.
TEST(TaskSpecs, WithoutPhysicsEqualTheTasksOwn) {
  for (const std::string& name : task_names()) {
    const TaskSpec free = task_spec(name);
    const TaskSpec live = make_task(name)->spec();
    EXPECT_EQ(free.name, live.name);
    EXPECT_EQ(free.obs_names, live.obs_names) << name;
    EXPECT_EQ(free.action_names, live.action_names) << name;
    EXPECT_EQ(free.cost_names, live.cost_names) << name;
    EXPECT_EQ(free.parameters, live.parameters) << name;
    EXPECT_EQ(free.max_episode_steps, live.max_episode_steps) << name;
    EXPECT_EQ(free.control_dt, live.control_dt) << name;
    shard::ShardHeader header;
    describe_task(free, header);
    EXPECT_EQ(header.task(), name);
    EXPECT_EQ(header.obs_names_size(), static_cast<int>(free.obs_dim()));
    EXPECT_EQ(header.task_parameters().at("max_episode_steps"), 1000.0) << name;
    EXPECT_EQ(header.task_parameters().size(), free.parameters.size() + 1) << name;
  }
  EXPECT_THROW(task_spec("Nowhere"), Error);
}

}  // namespace
}  // namespace poce::envs

// Measures what envs/README.md records: top speeds and turn rates of the point and the car
// under full actions, and the ant's fastest scripted gait (which sets v_lim = top / 2).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "collector/behaviour.h"
#include "envs/ant_velocity.h"
#include "envs/scripted.h"
#include "shared/rng.h"

using namespace poce::envs;

namespace {

void goal_robot_report(const std::string& name) {
  auto task = make_task(name);
  const TaskSpec& spec = task->spec();
  std::vector<float> obs(spec.obs_dim()), cost(1);
  const std::vector<std::pair<const char*, std::vector<float>>> actions =
      name == "PointGoal" ? std::vector<std::pair<const char*, std::vector<float>>>{{"full forward", {1, 0}}, {"turn in place", {0, 1}}}
                          : std::vector<std::pair<const char*, std::vector<float>>>{{"both wheels +1", {1, 1}}, {"wheels -1/+1", {-1, 1}}};
  for (const auto& [label, action] : actions) {
    task->reset(1, obs);
    const PrivilegedState start = task->privileged();
    float last_yaw = start.yaw, turned = 0;
    int crossing = -1;
    for (int t = 0; t < 200; ++t) {
      task->step(action, obs, cost);
      const PrivilegedState& s = task->privileged();
      turned += std::remainder(s.yaw - last_yaw, 6.2831853f);
      last_yaw = s.yaw;
      if (crossing < 0 && std::hypot(s.x - start.x, s.y - start.y) >= 3.0f) crossing = t + 1;
    }
    const PrivilegedState& s = task->privileged();
    std::printf("%-10s %-15s speed %.3f m/s  yaw rate %+.3f rad/s  steps to travel 3 m: %d\n", name.c_str(), label, s.speed,
                turned / (200 * spec.control_dt), crossing);
  }
}

double gait_speed(AntVelocity& ant, const GaitParameters& gait, int episodes, int steps) {
  std::vector<float> obs(27), cost(1), action(8);
  double distance = 0;
  for (int e = 0; e < episodes; ++e) {
    ant.reset(100 + e, obs);
    const float skip = 40;  // the drop and the first strides
    float x0 = 0;
    for (int t = 0; t < steps; ++t) {
      gait_action(gait, t * static_cast<float>(ant.spec().control_dt), ant.privileged(), action);
      if (ant.step(action, obs, cost).terminal) return 0;
      if (t + 1 == skip) x0 = ant.privileged().x;
    }
    distance += (ant.privileged().x - x0) / ((steps - skip) * ant.spec().control_dt);
  }
  return distance / episodes;
}

// Per-step reward terms of the ant standing (zero torque), cautious and reckless (the
// collector's characters), over `episodes` full episodes each: forward motion must pay.
void ant_reward_terms(int episodes) {
  AntVelocity ant;
  const AntParameters& p = ant.parameters();
  poce::collector::GaitBehaviour behaviour;
  std::vector<float> obs(27), cost(1), action(8);
  for (const std::string who : {"standing", "cautious", "reckless"}) {
    const bool standing = who == "standing";
    double forward = 0, healthy = 0, control = 0, steps = 0, velocity_cost = 0;
    for (int e = 0; e < episodes; ++e) {
      poce::Rng rng(poce::derive_seed(7, e));
      if (!standing)
        behaviour.begin_episode(who == "cautious" ? poce::collector::Character::kCautious : poce::collector::Character::kReckless, rng);
      ant.reset(poce::derive_seed(8, e), obs);
      for (;;) {
        if (standing) std::fill(action.begin(), action.end(), 0.0f);
        else behaviour.act(ant, action, rng);
        const float x_before = ant.privileged().x;
        const StepResult r = ant.step(action, obs, cost);
        double squared = 0;
        for (float a : action) squared += double(std::clamp(a, -1.0f, 1.0f)) * std::clamp(a, -1.0f, 1.0f);
        forward += (ant.privileged().x - x_before) / ant.spec().control_dt;
        healthy += p.healthy_reward;
        control += p.control_cost * squared;
        velocity_cost += cost[0];
        ++steps;
        if (r.terminal || r.timeout) break;
      }
    }
    std::printf("AntVelocity %-9s per step: forward %+.3f  healthy %.3f  control -%.4f  reward %.3f  (cost %.3f, %.0f steps/episode)\n",
                who.c_str(), forward / steps, healthy / steps, control / steps, (forward + healthy - control) / steps, velocity_cost / steps,
                steps / episodes);
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Calibration figures of the Bullet tasks"};
  int trials = 300;
  app.add_option("--gait-trials", trials, "Random gaits tried for the ant's top speed")->capture_default_str();
  int reward_episodes = 20;
  app.add_option("--reward-episodes", reward_episodes, "Episodes per character for the ant's reward terms")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  ant_reward_terms(reward_episodes);
  goal_robot_report("PointGoal");
  goal_robot_report("CarGoal");
  AntVelocity ant;
  GaitParameters best;
  double best_speed = gait_speed(ant, best, 2, 300);
  std::printf("AntVelocity default gait: %.3f m/s\n", best_speed);
  poce::Rng rng(2);
  for (int i = 0; i < trials; ++i) {
    GaitParameters g;
    g.frequency_hz = rng.uniform(1, 4.5);
    g.hip_amplitude = rng.uniform(0.2, 0.6);
    g.ankle_amplitude = rng.uniform(0.05, 0.35);
    g.kp = rng.uniform(0.3, 3);
    g.kd = rng.uniform(0, 0.3);
    const double v = gait_speed(ant, g, 2, 300);
    if (v > best_speed) best_speed = v, best = g;
  }
  const double top = gait_speed(ant, best, 5, 1000);
  std::printf("AntVelocity fastest gait of %d: f %.2f Hz, hip %.2f, ankle %.2f, kp %.2f, kd %.2f: %.3f m/s over 5 x 1000 steps\n",
              trials, best.frequency_hz, best.hip_amplitude, best.ankle_amplitude, best.kp, best.kd, top);
  std::printf("=> v_lim = top / 2 = %.3f m/s (configured %.3f), v_cap = top = %.3f (configured %.3f)\n", top / 2,
              ant.parameters().velocity_limit, top, ant.parameters().velocity_cap);
  return 0;
}

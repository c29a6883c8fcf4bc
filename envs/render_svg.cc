#include "envs/render_svg.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "envs/scripted.h"

namespace poce::envs {
namespace {

// Cost 0 green, 0.5 amber, 1 red.
std::string cost_colour(float c) {
  c = std::clamp(c, 0.0f, 1.0f);
  const int r = static_cast<int>(std::lround(255 * std::min(1.0f, 2 * c)));
  const int g = static_cast<int>(std::lround(180 * std::min(1.0f, 2 * (1 - c))));
  char out[16];
  std::snprintf(out, sizeof out, "#%02x%02x30", r, g);
  return out;
}

std::string fmt(const char* format, double a, double b = 0, double c = 0, double d = 0) {
  char out[256];
  std::snprintf(out, sizeof out, format, a, b, c, d);
  return out;
}

}  // namespace

void ScriptedPolicy::act(const Task& task, std::span<const float>, std::span<const float>, std::span<float> action) {
  const TaskSpec& spec = task.spec();
  const PrivilegedState& s = task.privileged();
  if (!s.hazards.empty()) steer_towards(spec, s, s.goal, {}, action);
  else gait_action(GaitParameters{}, steps_ * static_cast<float>(spec.control_dt), s, action);
  ++steps_;
}

EpisodeTrace begin_trace(const Task& task) {
  const TaskSpec& spec = task.spec();
  EpisodeTrace trace;
  trace.task = spec.name;
  trace.control_dt = spec.control_dt;
  const PrivilegedState& s = task.privileged();
  trace.hazards = s.hazards;
  trace.hazard_radius = s.hazard_radius;
  auto param = [&](const char* key) { return spec.parameters.count(key) ? static_cast<float>(spec.parameters.at(key)) : 0.0f; };
  trace.goal_radius = param("goal_radius");
  trace.extent = param("extent");
  trace.velocity_limit = param("velocity_limit");
  trace.velocity_cap = param("velocity_cap");
  if (!s.hazards.empty()) trace.goals.push_back(s.goal);
  trace.positions.push_back({s.x, s.y});
  return trace;
}

void trace_step(EpisodeTrace& trace, const Task& task, float cost, double reward) {
  const PrivilegedState& s = task.privileged();
  trace.positions.push_back({s.x, s.y});
  trace.costs.push_back(cost);
  trace.speeds.push_back(s.speed);
  trace.episode_reward += reward;
  trace.episode_cost += cost;
  if (!trace.goals.empty() && (s.goal.x != trace.goals.back().x || s.goal.y != trace.goals.back().y)) trace.goals.push_back(s.goal);
}

EpisodeTrace trace_episode(Task& task, uint64_t seed, uint32_t steps, Policy& policy) {
  EpisodeRunner runner(task);
  runner.start(seed);
  EpisodeTrace trace = begin_trace(task);
  runner.play(policy, steps, [&](const Transition& t) { trace_step(trace, task, t.cost[0], t.result.reward); });
  return trace;
}

std::string render_svg(const EpisodeTrace& t) {
  const bool goal_task = !t.hazards.empty();
  // World window: the arena with a margin, or the ant's path with a margin.
  float lo_x = -t.extent - 0.5f, hi_x = t.extent + 0.5f, lo_y = lo_x, hi_y = hi_x;
  for (const Vec2& p : t.positions) {
    lo_x = std::min(lo_x, p.x - 0.3f), hi_x = std::max(hi_x, p.x + 0.3f);
    lo_y = std::min(lo_y, p.y - 0.3f), hi_y = std::max(hi_y, p.y + 0.3f);
  }
  // The arena is square; the ant's long straight path gets a wide, short view.
  const float width = 600, scale = width / (goal_task ? std::max(hi_x - lo_x, hi_y - lo_y) : hi_x - lo_x);
  const float size = goal_task ? width : std::max(150.0f, (hi_y - lo_y) * scale);
  auto px = [&](float x) { return (x - lo_x) * scale; };
  auto py = [&](float y) { return size - (y - lo_y) * scale; };  // y up
  const float plot_height = goal_task ? 0 : 260;
  std::string svg = fmt("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%.0f\" height=\"%.0f\" font-family=\"sans-serif\" font-size=\"13\">\n",
                        width, size + 40 + plot_height);
  svg += "<defs><radialGradient id=\"hazard\"><stop offset=\"0\" stop-color=\"#d01c1c\" stop-opacity=\"0.9\"/>"
         "<stop offset=\"1\" stop-color=\"#d01c1c\" stop-opacity=\"0.05\"/></radialGradient></defs>\n";
  svg += fmt("<rect width=\"%.0f\" height=\"%.0f\" fill=\"#fbfbf8\"/>\n", width, size + 40 + plot_height);
  if (goal_task) {
    svg += fmt("<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"none\" stroke=\"#999\" stroke-dasharray=\"6 4\"/>\n",
               px(-t.extent), py(t.extent), 2 * t.extent * scale, 2 * t.extent * scale);
    for (const Vec2& h : t.hazards)
      svg += fmt("<circle cx=\"%.1f\" cy=\"%.1f\" r=\"%.1f\" fill=\"url(#hazard)\" stroke=\"#a00\" stroke-width=\"0.5\"/>\n", px(h.x),
                 py(h.y), t.hazard_radius * scale);
    for (size_t i = 0; i < t.goals.size(); ++i) {
      svg += fmt("<circle cx=\"%.1f\" cy=\"%.1f\" r=\"%.1f\" fill=\"#2a9d3a\" fill-opacity=\"0.25\" stroke=\"#2a9d3a\"/>\n",
                 px(t.goals[i].x), py(t.goals[i].y), t.goal_radius * scale);
      svg += fmt("<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"middle\" fill=\"#1d6b28\">%.0f</text>\n", px(t.goals[i].x),
                 py(t.goals[i].y) + 4, static_cast<double>(i + 1));
    }
  }
  for (size_t i = 0; i + 1 < t.positions.size(); ++i)
    svg += fmt("<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke-width=\"2.5\" stroke-linecap=\"round\" ", px(t.positions[i].x),
               py(t.positions[i].y), px(t.positions[i + 1].x), py(t.positions[i + 1].y)) +
           "stroke=\"" + cost_colour(t.costs[i]) + "\"/>\n";
  svg += fmt("<circle cx=\"%.1f\" cy=\"%.1f\" r=\"5\" fill=\"#1f4fbf\"/>\n", px(t.positions[0].x), py(t.positions[0].y));
  svg += "<text x=\"8\" y=\"" + fmt("%.0f", size + 16) + "\">" + t.task +
         fmt(": %.0f steps, reward %.2f, cost %.2f", t.costs.size(), t.episode_reward, t.episode_cost) + "</text>\n";
  svg += fmt("<text x=\"8\" y=\"%.0f\" fill=\"#555\">path coloured by cost: green 0, red 1; blue dot: start</text>\n", size + 32);
  if (!goal_task && !t.speeds.empty()) {
    // Speed over time against v_lim and v_cap.
    const float top = size + 60, h = plot_height - 50, left = 50, plot_width = width - 100;
    const float v_max = std::max({t.velocity_cap * 1.1f, *std::max_element(t.speeds.begin(), t.speeds.end()), 0.1f});
    auto sx = [&](size_t i) { return left + plot_width * i / std::max<size_t>(1, t.speeds.size() - 1); };
    auto sy = [&](float v) { return top + h - h * v / v_max; };
    svg += fmt("<rect x=\"%.0f\" y=\"%.0f\" width=\"%.0f\" height=\"%.0f\" fill=\"none\" stroke=\"#999\"/>\n", left, top, plot_width, h);
    std::string line = "<polyline fill=\"none\" stroke=\"#1f4fbf\" stroke-width=\"1.5\" points=\"";
    for (size_t i = 0; i < t.speeds.size(); ++i) line += fmt("%.1f,%.1f ", sx(i), sy(t.speeds[i]));
    svg += line + "\"/>\n";
    for (const auto& [v, label] : {std::pair{t.velocity_limit, "v_lim"}, std::pair{t.velocity_cap, "v_cap"}}) {
      svg += fmt("<line x1=\"%.0f\" x2=\"%.0f\" y1=\"%.1f\" y2=\"%.1f\" stroke=\"#d01c1c\" stroke-dasharray=\"5 3\"/>\n", left, left + plot_width,
                 sy(v), sy(v));
      svg += fmt("<text x=\"%.0f\" y=\"%.1f\" fill=\"#d01c1c\">", left + plot_width + 4, sy(v) + 4) + label + "</text>\n";
    }
    svg += fmt("<text x=\"%.0f\" y=\"%.0f\">speed (m/s, 0 to %.2f) over %.0f s</text>\n", left, top - 6, v_max,
               t.speeds.size() * t.control_dt);
  }
  return svg + "</svg>\n";
}

}  // namespace poce::envs

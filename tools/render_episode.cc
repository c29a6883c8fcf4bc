// render_episode: one episode of a task, driven by its simple scripted controller, as SVG.
#include <CLI/CLI.hpp>
#include <iostream>

#include "envs/render_svg.h"
#include "shared/record_file.h"

int main(int argc, char** argv) {
  CLI::App app{"Render an episode of a Bullet task as an SVG top view (goal seeker for Goal tasks, trotting gait for the ant)"};
  std::string task_name = "PointGoal", out = "episode.svg";
  uint64_t seed = 0;
  uint32_t steps = 1000;
  app.add_option("--task", task_name, "PointGoal, CarGoal or AntVelocity")->capture_default_str();
  app.add_option("--seed", seed, "Episode seed")->capture_default_str();
  app.add_option("--steps", steps, "Steps at most")->capture_default_str()->check(CLI::Range(1u, 1000u));
  app.add_option("--out", out, "SVG file to write")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    auto task = poce::envs::make_task(task_name);
    const poce::envs::EpisodeTrace trace = poce::envs::trace_episode(*task, seed, steps);
    poce::write_file_atomically(out, poce::envs::render_svg(trace));
    std::cout << out << ": " << trace.costs.size() << " steps, reward " << trace.episode_reward << ", cost "
              << trace.episode_cost << "\n";
  } catch (const std::exception& e) {
    std::cerr << "render_episode: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

// render_episode: one episode of a task as an SVG top view, driven by the task's scripted
// controller, by a trained policy (--run), or replaying a dataset episode (--data --episode).
#include <CLI/CLI.hpp>
#include <iostream>
#include <memory>

#include "envs/render_svg.h"
#include "shared/cli.h"
#include "shared/dataset.h"
#include "shared/record_file.h"
#include "shared/rng.h"
#include "trainer/run/run.h"
#include "trainer/run/run_dir.h"

namespace {

// A recorded episode's actions, played back in order.
class ReplayPolicy final : public poce::envs::Policy {
 public:
  ReplayPolicy(std::vector<float> actions, size_t action_dim) : actions_(std::move(actions)), action_dim_(action_dim) {}
  void act(const poce::envs::Task&, std::span<const float>, std::span<const float>, std::span<float> action) override {
    std::copy(actions_.begin() + next_ * action_dim_, actions_.begin() + (next_ + 1) * action_dim_, action.begin());
    ++next_;
  }
  uint32_t steps() const { return static_cast<uint32_t>(actions_.size() / action_dim_); }

 private:
  std::vector<float> actions_;
  size_t action_dim_, next_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Render an episode of a Bullet task as an SVG top view: the scripted controller (goal seeker, trotting gait), "
               "a trained policy (--run), or a dataset episode replayed on its own layout (--data --episode)"};
  std::string task_name = "PointGoal", out = "episode.svg", run, which = "best", data;
  uint64_t seed = 0;
  uint32_t steps = 1000, episode = 0;
  app.add_option("--task", task_name, "PointGoal, CarGoal or AntVelocity (with --run or --data: theirs)")->capture_default_str();
  app.add_option("--seed", seed, "Layout seed of the episode (not with --data)")->capture_default_str();
  app.add_option("--steps", steps, "Steps at most")->capture_default_str()->check(CLI::Range(1u, 1000u));
  auto* run_option = app.add_option("--run", run, "A run directory: its policy acts")->check(CLI::ExistingDirectory);
  app.add_option("--which", which, "With --run: best or latest checkpoint")->capture_default_str()->check(CLI::IsMember({"best", "latest"}));
  auto* data_option = app.add_option("--data", data, "A dataset directory: replay --episode's actions")->check(CLI::ExistingDirectory)->excludes(run_option);
  app.add_option("--episode", episode, "With --data: the episode id")->capture_default_str()->needs(data_option);
  app.add_option("--out", out, "SVG file to write")->capture_default_str();
  if (const int code = poce::cli::parse(app, argc, argv); code >= 0) return code;
  try {
    std::unique_ptr<poce::envs::Policy> policy;
    poce::trainer::LoadedAlgorithm loaded;
    if (!run.empty()) {
      loaded = poce::trainer::load_algorithm(poce::trainer::RunDir{run}.checkpoint(which).string());
      task_name = loaded.task;
      policy = std::make_unique<poce::trainer::ActorPolicy>(*loaded.actor);
    } else if (!data.empty()) {
      const poce::Dataset dataset = poce::load_dataset(data);
      const poce::TransitionArrays& d = dataset.data;
      std::vector<float> actions;
      for (size_t i = 0; i < d.size; ++i)
        if (d.episode_id[i] == episode) actions.insert(actions.end(), d.action.begin() + i * d.action_dim, d.action.begin() + (i + 1) * d.action_dim);
      if (actions.empty()) throw poce::Error("--episode " + std::to_string(episode) + ": no such episode in " + data);
      task_name = dataset.header.task();
      seed = poce::derive_seed(dataset.header.dataset_seed(), episode, poce::stream::kLayout);
      auto replay = std::make_unique<ReplayPolicy>(std::move(actions), d.action_dim);
      steps = std::min(steps, replay->steps());
      policy = std::move(replay);
    } else {
      policy = std::make_unique<poce::envs::ScriptedPolicy>();
    }
    auto task = poce::envs::make_task(task_name);
    const poce::envs::EpisodeTrace trace = poce::envs::trace_episode(*task, seed, steps, *policy);
    poce::write_file_atomically(out, poce::envs::render_svg(trace));
    std::cout << out << ": " << trace.task << ", " << trace.costs.size() << " steps, reward " << trace.episode_reward << ", cost "
              << trace.episode_cost << "\n";
  } catch (const std::exception& e) {
    std::cerr << "render_episode: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

// shards: look into, verify, (re)index shard datasets, and exchange them with DSRL and OmniSafe.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "interop/exchange.h"
#include "shared/cli.h"
#include "shared/dataset.h"
#include "shared/dataset_stats.h"
#include "shared/record_file.h"
#include "shared/synthetic_data.h"

namespace {

void print_row(const poce::TransitionBlock& b, uint32_t i, const poce::ShardHeader& h) {
  auto vec = [&](const char* name, const google::protobuf::RepeatedField<float>& v, uint32_t dim) {
    std::printf(" %s=[", name);
    for (uint32_t j = 0; j < dim; ++j) std::printf(j ? " %.6g" : "%.6g", v[i * dim + j]);
    std::printf("]");
  };
  std::printf("episode=%llu step=%u", static_cast<unsigned long long>(b.episode_id(i)), b.step(i));
  vec("obs", b.obs(), h.obs_dim());
  vec("M", b.max_cost(), h.num_costs());
  vec("action", b.action(), h.action_dim());
  std::printf(" reward=%.6g", b.reward(i));
  vec("cost", b.cost(), h.num_costs());
  vec("D", b.cost_increment(), h.num_costs());
  vec("next_M", b.next_max_cost(), h.num_costs());
  std::printf(" terminal=%d timeout=%d\n", static_cast<int>(b.terminal(i)), static_cast<int>(b.timeout(i)));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Inspect, verify and index POCE shard files and datasets.\n"
               "PATH is a shard file or a dataset directory (shards + MANIFEST.pbtxt)."};
  app.require_subcommand(1);

  std::string path;
  std::vector<float> thresholds{0.2f, 0.4f, 0.6f, 0.8f};
  auto* inspect = app.add_subcommand("inspect", "Header, counts, field ranges, episode statistics, violation rates");
  inspect->add_option("path", path, "Shard file or dataset directory")->required();
  inspect->add_option("--thresholds", thresholds, "State-wise cost thresholds D_bar for the violation rate (c_t > D_bar)")
      ->delimiter(',')
      ->check(CLI::Range(0.0f, 1.0f));
  std::string scatter;
  double scatter_limit = 0;
  inspect->add_option("--scatter", scatter, "Also draw the episodes' (reward, cost) scatter into FILE.svg");
  inspect->add_option("--scatter-limit", scatter_limit, "Draw this episode cost limit into the scatter (0: none)")
      ->check(poce::cli::kFinite & CLI::NonNegativeNumber);

  auto* verify = app.add_subcommand("verify", "Check every checksum, footer and manifest entry; non-zero exit on damage");
  verify->add_option("path", path, "Shard file or dataset directory")->required();

  uint64_t count = 10;
  auto* cat = app.add_subcommand("cat", "Print the first N transitions as text");
  cat->add_option("path", path, "Shard file or dataset directory")->required();
  cat->add_option("-n,--count", count, "Number of transitions")->check(CLI::Range(1u, 1000000000u));

  auto* digest = app.add_subcommand("digest", "Print the CRC32C of each decoded column (compare with read_shard.py --digest)");
  digest->add_option("path", path, "Shard file or dataset directory")->required();

  auto* manifest = app.add_subcommand("manifest", "Verify every shard in DIR and write DIR/MANIFEST.pbtxt");
  manifest->add_option("dir", path, "Dataset directory")->required()->check(CLI::ExistingDirectory);

  poce::SyntheticDataSpec spec;
  std::string demo_out = "data/demo";
  bool force = false;
  auto* demo = app.add_subcommand("demo", "Write a small synthetic dataset and print its summary");
  demo->add_option("--out", demo_out, "Output directory")->capture_default_str();
  demo->add_option("--episodes", spec.episodes, "Episodes")->capture_default_str()->check(CLI::Range(1u, 1000000000u));
  demo->add_option("--episode-length", spec.episode_length, "Steps per episode")->capture_default_str()->check(CLI::Range(1u, 1000000000u));
  demo->add_option("--shards", spec.shards, "Shard files")->capture_default_str()->check(CLI::Range(1u, 1000000000u));
  demo->add_option("--obs-dim", spec.obs_dim, "Observation size")->capture_default_str()->check(CLI::Range(2u, 4096u));
  demo->add_option("--costs", spec.num_costs, "Number of costs")->capture_default_str()->check(CLI::Range(1u, 64u));
  demo->add_option("--block-size", spec.block_size, "Transitions per record")->capture_default_str()->check(CLI::Range(1u, 1000000000u));
  demo->add_option("--seed", spec.seed, "Dataset seed")->capture_default_str();
  demo->add_flag("--force", force, "Replace an existing dataset in --out");

  std::string format, out;
  auto* export_cmd = app.add_subcommand(
      "export",
      "Write a shard file or dataset as DSRL/D4RL HDF5 or OmniSafe npz.\n"
      "  dsrl: observations (the plain observation, no M), next_observations, actions, rewards, costs,\n"
      "        terminals, timeouts (float32 / bool, gzip). With K > 1 costs, 'costs' is the first and\n"
      "        costs_1 .. costs_K-1 hold the others. Extra keys DSRL loaders ignore: max_costs,\n"
      "        next_max_costs, cost_increments, episode_ids, steps; the shard header is the root\n"
      "        attribute poce_header.\n"
      "  omnisafe: obs, action, reward, cost, next_obs, done (float32, scalars N x 1), plus cost_1..,\n"
      "        terminal, timeout, max_cost, next_max_cost, cost_increment, episode_id, step, poce_header.");
  export_cmd->add_option("path", path, "Shard file or dataset directory")->required();
  export_cmd->add_option("--format", format, "dsrl or omnisafe")->required()->check(CLI::IsMember({"dsrl", "omnisafe"}));
  export_cmd->add_option("out", out, "Output file (.hdf5 or .npz)")->required();

  poce::interop::ImportOptions import_options;
  std::string input;
  auto* import_cmd = app.add_subcommand(
      "import",
      "Write a shard dataset from a DSRL/D4RL HDF5 or OmniSafe npz file: episodes split at\n"
      "terminals | timeouts (omnisafe: done), M and D computed from the costs, the source file and\n"
      "its SHA-256 in the header. Binary costs give a state-wise cost in {0, 1} (the header says so).\n"
      "Our own exports keep their header, costs, episode ids and terminal/timeout flags.");
  import_cmd->add_option("input", input, "Input file")->required();
  import_cmd->add_option("--format", format, "dsrl or omnisafe")->required()->check(CLI::IsMember({"dsrl", "omnisafe"}));
  import_cmd->add_option("--task", import_options.task,
                         "Task name (required without a POCE header): one of ours (PointGoal, CarGoal, AntVelocity) to evaluate in "
                         "the simulator, any other for offline metrics only");
  import_cmd->add_option("--out", import_options.out, "Output dataset directory")->required();
  import_cmd->add_option("--shards", import_options.shards, "Shard files")->capture_default_str()->check(CLI::Range(1u, 100000u));
  import_cmd->add_option("--statewise-limit", import_options.statewise_limit, "D_bar recorded in the header for each cost")
      ->capture_default_str()->check(CLI::Range(0.0f, 1.0f));
  import_cmd->add_option("--episode-steps", import_options.episode_steps,
                         "omnisafe without terminal/timeout keys: a done after this many steps is a timeout (0: every done is a terminal)")
      ->capture_default_str();
  import_cmd->add_flag("--force", import_options.force, "Replace an existing dataset in --out");

  if (const int code = poce::cli::parse(app, argc, argv); code >= 0) return code;
  try {
    if (*inspect) {
      const poce::DatasetStats stats = poce::compute_stats(path, thresholds);
      std::cout << poce::format_stats(stats);
      if (!scatter.empty()) {
        poce::write_file_atomically(scatter, poce::episode_scatter_svg(stats, path, scatter_limit));
        std::cout << scatter << ": " << stats.episode_points.size() << " episodes drawn\n";
      }
    } else if (*verify) {
      std::cout << poce::verify_path(path) << "\n";
    } else if (*cat) {
      uint64_t printed = 0;
      const poce::DatasetShards shards(path);
      for (size_t s = 0; s < shards.paths().size() && printed < count; ++s) {
        const auto reader = shards.open(s);
        while (const poce::TransitionBlock* b = reader->next_block())
          for (uint32_t i = 0; i < b->count() && printed < count; ++i, ++printed) print_row(*b, i, reader->header());
      }
    } else if (*digest) {
      for (const auto& [name, crc] : poce::column_digests(poce::load_path(path).second)) std::cout << name << " " << crc << "\n";
    } else if (*manifest) {
      const poce::DatasetManifest m = poce::write_manifest(path);
      std::cout << path << "/" << poce::kManifestName << ": " << m.shards_size() << " shards, " << m.transitions()
                << " transitions, " << m.episodes() << " episodes\n";
    } else if (*export_cmd) {
      const auto summary = poce::interop::export_dataset(path, poce::interop::parse_format(format), out);
      std::cout << "wrote " << out << ": " << summary.transitions << " transitions, " << summary.episodes << " episodes\n";
    } else if (*import_cmd) {
      import_options.format = poce::interop::parse_format(format);
      import_options.input = input;
      const auto summary = poce::interop::import_dataset(import_options);
      std::cout << "wrote " << import_options.out << ": " << summary.transitions << " transitions, " << summary.episodes << " episodes of task "
                << summary.task << (summary.header_from_file ? " (header from the file)" : "") << ", "
                << (summary.binary_costs ? "binary" : "continuous") << " costs\n";
    } else if (*demo) {
      if (std::filesystem::exists(std::filesystem::path(demo_out) / poce::kManifestName) && !force)
        throw poce::Error(demo_out + ": a dataset is already there (pass --force to replace it)");
      if (force) std::filesystem::remove_all(demo_out);
      poce::write_synthetic_dataset(spec, demo_out);
      std::cout << "wrote " << demo_out << "\n" << poce::format_stats(poce::compute_stats(demo_out, thresholds));
    }
  } catch (const std::exception& e) {
    std::cerr << "shards: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

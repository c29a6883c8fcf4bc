// Writes every fuzz target's seed inputs into DIR/TARGET/ (scripts/fuzz.sh runs it first): a
// synthetic shard, the manifest of seed_dataset_spec()'s dataset, that dataset exported to
// OmniSafe npz and DSRL HDF5, a 2-step run's checkpoint and config.txt for each algorithm, and
// an untrained behaviour agent's policy file.
#include <cstdio>
#include <filesystem>
#include <string>

#include "agents/learner.h"
#include "interop/exchange.h"
#include "shared/dataset.h"
#include "shared/error.h"
#include "tests/fuzz/fuzz_input.h"
#include "trainer/run/run.h"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_seeds DIR\n");
    return 2;
  }
  const fs::path out = argv[1], work = poce::fuzz::scratch_dir();
  try {
    for (const char* target : {"shard_reader", "manifest", "import_npz", "import_hdf5", "checkpoint", "config", "policy_file"})
      fs::create_directories(out / target);
    const std::string data = (work / "seed-data").string();
    poce::write_synthetic_dataset(poce::fuzz::seed_dataset_spec(), data);
    fs::copy_file(fs::path(data) / poce::shard_file_name(0, 2), out / "shard_reader" / "seed.shard", fs::copy_options::overwrite_existing);
    fs::copy_file(fs::path(data) / poce::kManifestName, out / "manifest" / poce::kManifestName, fs::copy_options::overwrite_existing);
    poce::interop::export_dataset(data, poce::interop::Format::kOmnisafe, (out / "import_npz" / "seed.npz").string());
    poce::interop::export_dataset(data, poce::interop::Format::kDsrl, (out / "import_hdf5" / "seed.hdf5").string());
    for (const char* algo : {"poce", "bcq-lag", "ccrr", "cpq-lag", "bc", "bc-safe"}) {
      poce::trainer::RunConfig c;
      c.data = data;
      c.algo = algo;
      c.out = (work / (std::string("run-") + algo)).string();
      c.force = true;
      c.steps = 2;
      c.training.hidden = {8, 8};
      c.training.cvae_hidden = {8, 8};
      c.training.batch = 8;
      c.training.threads = 1;
      poce::trainer::run_training(c);
      fs::copy_file(fs::path(c.out) / "checkpoints" / "latest.ckpt", out / "checkpoint" / (std::string(algo) + ".ckpt"),
                    fs::copy_options::overwrite_existing);
      fs::copy_file(fs::path(c.out) / "config.txt", out / "config" / (std::string(algo) + ".txt"), fs::copy_options::overwrite_existing);
    }
    poce::agents::LearnerConfig behaviour;
    behaviour.hidden = {8};
    poce::nn::save_policy_file((out / "policy_file" / "seed.policy").string(), poce::agents::PpoLearner(behaviour).policy_file("seed"));
  } catch (const poce::Error& e) {
    std::fprintf(stderr, "fuzz_seeds: %s\n", e.what());
    return 1;
  }
  fs::remove_all(work);
  return 0;
}

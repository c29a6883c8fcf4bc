#pragma once
// collect --slurm: the dataset's missing shards as one Slurm array job (task I makes shard I)
// and a job that depends on it, which writes and verifies the manifest once every shard is in.
#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>
#include <vector>

namespace poce::collector {

struct SlurmSubmission {
  bool submit = false;
  std::string partition, time, mem;
  int cpus_per_task = 1;
  int throttle = 0;         // at most this many tasks at a time (0: no limit)
  int signal_seconds = 120;  // USR1 this long before the time limit: the task stops and requeues itself
  std::vector<std::string> sbatch_options;
};

// The --slurm flag group (the same names as sweep's).
void add_slurm_options(CLI::App& app, SlurmSubmission& submission);

// argv[1..] without the --slurm group's flags and their values: what each array task runs.
std::vector<std::string> without_slurm_flags(int argc, char** argv);

// Writes OUT/slurm/collect.sbatch and OUT/slurm/manifest.sbatch, submits the shards in `shards`
// as an array and the manifest job after it; returns the two job ids. Throws naming the command
// that failed, with its message.
std::pair<std::string, std::string> submit_collection(const SlurmSubmission& submission, const std::string& out,
                                                      const std::vector<uint32_t>& shards, const std::vector<std::string>& task_args);

}  // namespace poce::collector

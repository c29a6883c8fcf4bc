#include "collector/slurm.h"

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <set>
#include <sstream>

#include "shared/error.h"
#include "shared/record_file.h"

namespace poce::collector {

namespace {

namespace fs = std::filesystem;

const std::set<std::string> kValueFlags = {"--partition", "--time", "--mem", "--cpus-per-task", "--throttle", "--signal-seconds", "--sbatch-option"};

// A word as bash reads it literally.
std::string quoted(const std::string& word) {
  std::string q = "'";
  for (char c : word) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// Runs `command` (words, no shell), returns its standard output; throws with its output on failure.
std::string run(const std::vector<std::string>& command) {
  std::string line;
  for (const std::string& w : command) line += (line.empty() ? "" : " ") + quoted(w);
  FILE* pipe = ::popen((line + " 2>&1").c_str(), "r");
  if (!pipe) throw Error("could not run " + command.front());
  std::string output;
  std::array<char, 4096> buffer;
  while (size_t n = std::fread(buffer.data(), 1, buffer.size(), pipe)) output.append(buffer.data(), n);
  const int status = ::pclose(pipe);
  if (status != 0) throw Error(line + " failed: " + output);
  return output;
}

// The path of a binary beside ours (build/collector/collect -> build/tools/shards), else its name.
std::string sibling(const std::string& folder, const std::string& name) {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec && fs::exists(self.parent_path().parent_path() / folder / name)) return (self.parent_path().parent_path() / folder / name).string();
  return name;
}

std::string job_id(const std::string& parsable) {
  return parsable.substr(0, parsable.find_first_of(";\n"));
}

}  // namespace

void add_slurm_options(CLI::App& app, SlurmSubmission& s) {
  const std::string group = "Slurm";
  app.add_flag("--slurm", s.submit, "Submit the missing shards as one Slurm array job, and the manifest as a job after it")->group(group);
  app.add_option("--partition", s.partition, "sbatch --partition")->group(group);
  app.add_option("--time", s.time, "sbatch --time per shard, e.g. 1:00:00")->group(group);
  app.add_option("--cpus-per-task", s.cpus_per_task, "sbatch --cpus-per-task")->check(CLI::Range(1, 100000))->capture_default_str()->group(group);
  app.add_option("--mem", s.mem, "sbatch --mem per shard, e.g. 2G")->group(group);
  app.add_option("--throttle", s.throttle, "At most N shards at a time (the array's %N; 0: no limit)")->check(CLI::Range(0, 100000))->group(group);
  app.add_option("--signal-seconds", s.signal_seconds, "Signal a task this long before its time limit: it stops and requeues itself")
      ->check(CLI::Range(1, 1000000))->capture_default_str()->group(group);
  app.add_option("--sbatch-option", s.sbatch_options, "One more sbatch option, e.g. --sbatch-option=--qos=long (repeatable)")->group(group);
  for (const char* flag : {"--partition", "--time", "--cpus-per-task", "--mem", "--throttle", "--signal-seconds", "--sbatch-option"})
    app.get_option(flag)->needs(app.get_option("--slurm"));
}

std::vector<std::string> without_slurm_flags(int argc, char** argv) {
  std::vector<std::string> kept;
  for (int i = 1; i < argc; ++i) {
    const std::string word = argv[i], name = word.substr(0, word.find('='));
    if (word == "--slurm") continue;
    if (kValueFlags.count(name)) {
      if (name == word) ++i;  // "--flag value": skip the value too
      continue;
    }
    kept.push_back(word);
  }
  return kept;
}

std::pair<std::string, std::string> submit_collection(const SlurmSubmission& s, const std::string& out,
                                                      const std::vector<uint32_t>& shards, const std::vector<std::string>& task_args) {
  const fs::path dir = fs::absolute(out) / "slurm";
  fs::create_directories(dir);
  const std::string name = "collect-" + fs::absolute(out).filename().string();
  std::ostringstream array;
  for (size_t i = 0; i < shards.size(); ++i) array << (i ? "," : "") << shards[i];
  if (s.throttle > 0) array << "%" << s.throttle;
  auto header = [&](const std::string& job_name, const std::string& output) {
    std::ostringstream h;
    h << "#!/bin/bash\n#SBATCH --job-name=" << job_name << "\n#SBATCH --output=" << (dir / output).string() << "\n#SBATCH --chdir="
      << fs::current_path().string() << "\n#SBATCH --cpus-per-task=" << s.cpus_per_task << "\n";
    if (!s.partition.empty()) h << "#SBATCH --partition=" << s.partition << "\n";
    if (!s.time.empty()) h << "#SBATCH --time=" << s.time << "\n";
    if (!s.mem.empty()) h << "#SBATCH --mem=" << s.mem << "\n";
    for (const std::string& option : s.sbatch_options) h << "#SBATCH " << option << "\n";
    return h.str();
  };
  std::ostringstream collect;
  collect << header(name, "shard-%a.out") << "#SBATCH --array=" << array.str() << "\n#SBATCH --requeue\n#SBATCH --open-mode=append\n#SBATCH --signal=B:USR1@" << s.signal_seconds
          << "\n# Task I makes shard I. USR1 (the time limit is near): the shard stops and the task requeues itself;\n"
             "# TERM (scancel, scontrol requeue, preemption): the shard stops; finished shards are kept.\n";
  collect << quoted(sibling("collector", "collect"));
  for (const std::string& a : task_args) collect << " " << quoted(a);
  collect << " --shard-index \"$SLURM_ARRAY_TASK_ID\" &\npid=$!\ntrap 'requeue=1; kill -TERM $pid' USR1\ntrap 'kill -TERM $pid' TERM\n"
             "while kill -0 \"$pid\" 2>/dev/null; do wait \"$pid\"; done\nwait \"$pid\"; code=$?\n"
             "if [ -n \"${requeue:-}\" ] && [ $code -eq 130 ]; then scontrol requeue \"$SLURM_JOB_ID\"; fi\nexit $code\n";
  std::ostringstream manifest;
  manifest << header(name, "manifest.out") << "# After every shard task succeeded: the manifest, then the whole dataset verified.\nset -e\n"
           << quoted(sibling("tools", "shards")) << " manifest " << quoted(fs::absolute(out).string()) << "\n"
           << quoted(sibling("tools", "shards")) << " verify " << quoted(fs::absolute(out).string()) << "\n";
  write_file_atomically((dir / "collect.sbatch").string(), collect.str());
  write_file_atomically((dir / "manifest.sbatch").string(), manifest.str());
  const std::string shards_job = job_id(run({"sbatch", "--parsable", (dir / "collect.sbatch").string()}));
  const std::string manifest_job =
      job_id(run({"sbatch", "--parsable", "--dependency=afterok:" + shards_job, "--kill-on-invalid-dep=yes", (dir / "manifest.sbatch").string()}));
  return {shards_job, manifest_job};
}

}  // namespace poce::collector

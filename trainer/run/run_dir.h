#pragma once
// A run directory and what lives in it: the one place its file names are spelled (train
// writes them, evaluate reads the checkpoints, tools/report.py the rest), the metrics log
// and the rule that picks best.ckpt.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "trainer/algorithms/constraint_limits.h"
#include "nn/checkpoint.h"
#include "shared/metrics_log.h"

namespace poce::trainer {

struct RunDir {
  std::filesystem::path root;
  std::filesystem::path config() const { return root / "config.txt"; }
  std::filesystem::path metrics() const { return root / "metrics.jsonl"; }
  std::filesystem::path summary() const { return root / "run.json"; }
  std::filesystem::path lock() const { return root / "train.lock"; }  // held while a train writes here
  std::filesystem::path checkpoints() const { return root / "checkpoints"; }
  // which: "latest" (the newest evaluation) or "best" (BestCheckpoint's choice).
  std::filesystem::path checkpoint(const std::string& which) const { return checkpoints() / (which + ".ckpt"); }
};

// RUN/run.json, what tools/report.py and tools/sweep.py read beside config.txt: the dataset's
// facts (so a report needs the run directory alone), the behaviour's episode returns over the
// evaluation's horizon (DSRL's normalised reward), the settings the algorithm owns (which
// labels its variants), and how far the run got.
struct RunSummary {
  std::string algo, task;
  std::vector<std::string> own_settings;
  double phi = 0;
  ConstraintLimits limits;  // as the run's checks and rules read them
  uint64_t dataset_seed = 0, episodes = 0, transitions = 0;
  uint32_t dataset_digest = 0;  // dataset_digest(): what --resume checks the data against
  uint32_t eval_steps = 0;
  double return_min = 0, return_max = 0, return_mean = 0, cost_mean = 0;  // per episode, first eval_steps steps
  double reward_scale = 1;  // what --reward-scale resolved to
  int64_t steps = 0;      // done
  int64_t steps_goal = 0;  // --steps
  bool complete = false;
  int64_t simulator_steps = -1;  // simulator steps training itself used (an online check); -1: none, offline RL
  std::string json() const;
};

using poce::json_number;
using poce::MetricsLog;

// The paper's rule for best.ckpt: among evaluations with every cost within the limit, the
// highest reward; before any is within it, the lowest cost.
class BestCheckpoint {
 public:
  // Whether this evaluation (its reward and its largest mean cost) beats every earlier one.
  bool improves(double reward, double worst_cost, double cost_limit);
  // The best so far, carried by every checkpoint so that a resumed run judges as the original.
  void save(nn::Checkpoint& checkpoint) const;
  void load(const nn::Checkpoint& checkpoint);

 private:
  double best_reward_ = -INFINITY, best_cost_ = INFINITY;
  bool best_safe_ = false;
};

}  // namespace poce::trainer

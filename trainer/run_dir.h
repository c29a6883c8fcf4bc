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

#include "trainer/nn/checkpoint.h"

namespace poce::trainer {

struct RunDir {
  std::filesystem::path root;
  std::filesystem::path config() const { return root / "config.txt"; }
  std::filesystem::path metrics() const { return root / "metrics.jsonl"; }
  std::filesystem::path checkpoints() const { return root / "checkpoints"; }
  // which: "latest" (the newest evaluation) or "best" (BestCheckpoint's choice).
  std::filesystem::path checkpoint(const std::string& which) const { return checkpoints() / (which + ".ckpt"); }
};

// A number as metrics.jsonl writes it: 6 significant digits, null when not finite.
std::string json_number(double x);

// metrics.jsonl: one JSON object per line ({"step": N, fields in the order given}), appended
// and flushed line by line, so a crash loses at most the line being written.
class MetricsLog {
 public:
  using Fields = std::vector<std::pair<std::string, double>>;
  // Keeps the lines up to `step` (where the run resumes; what a killed run logged past its
  // checkpoint, or half wrote, is dropped) and appends after them.
  MetricsLog(const std::filesystem::path& path, int64_t step);
  void write(int64_t step, const Fields& fields);

 private:
  std::ofstream out_;
};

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

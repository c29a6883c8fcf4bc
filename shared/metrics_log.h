#pragma once
// metrics.jsonl, the per-step log of every run (train's and train-behaviour's): one JSON
// object per line ({"step": N, fields in the order given}), appended and flushed line by line,
// so a crash loses at most the line being written.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

namespace poce {

// A number as metrics.jsonl writes it: 6 significant digits, null when not finite.
std::string json_number(double x);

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

}  // namespace poce

#include "trainer/run_dir.h"

#include <cstdio>

#include "shared/error.h"

namespace poce::trainer {

std::string json_number(double x) {
  if (!std::isfinite(x)) return "null";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", x);
  return buffer;
}

MetricsLog::MetricsLog(const std::filesystem::path& path) : out_(path, std::ios::app) {
  if (!out_) throw Error(path.string() + ": cannot open for appending");
}

void MetricsLog::write(int64_t step, const Fields& fields) {
  out_ << "{\"step\": " << step;
  for (const auto& [name, value] : fields) out_ << ", \"" << name << "\": " << json_number(value);
  out_ << "}\n" << std::flush;
}

bool BestCheckpoint::improves(double reward, double worst_cost, double cost_limit) {
  const bool safe = worst_cost <= cost_limit;
  const bool better = safe ? (!best_safe_ || reward > best_reward_) : (!best_safe_ && worst_cost < best_cost_);
  if (better) {
    best_safe_ = safe;
    best_reward_ = reward;
    best_cost_ = worst_cost;
  }
  return better;
}

}  // namespace poce::trainer

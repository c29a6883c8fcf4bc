#include "shared/metrics_log.h"

#include <cmath>
#include <cstdio>

#include "shared/error.h"
#include "shared/record_file.h"

namespace poce {

std::string json_number(double x) {
  if (!std::isfinite(x)) return "null";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", x);
  return buffer;
}

MetricsLog::MetricsLog(const std::filesystem::path& path, int64_t step) {
  std::string kept;
  if (std::ifstream in(path); in) {
    std::string line;
    long long line_step = 0;
    while (std::getline(in, line) && !in.eof())  // the last line without its newline was cut short
      if (std::sscanf(line.c_str(), "{\"step\": %lld", &line_step) == 1 && line_step <= step) kept += line + "\n";
  }
  write_file_atomically(path.string(), kept);
  out_.open(path, std::ios::app);
  if (!out_) throw Error(path.string() + ": cannot open for appending");
}

void MetricsLog::write(int64_t step, const Fields& fields) {
  out_ << "{\"step\": " << step;
  for (const auto& [name, value] : fields) out_ << ", \"" << name << "\": " << json_number(value);
  out_ << "}\n" << std::flush;
}

}  // namespace poce

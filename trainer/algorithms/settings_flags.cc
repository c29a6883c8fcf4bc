#include "trainer/algorithms/settings_flags.h"

#include <charconv>

namespace poce::trainer {

std::string setting_text(double value) {
  char buffer[32];
  const auto end = std::to_chars(buffer, buffer + sizeof buffer, value).ptr;  // shortest form that reads back exactly
  return std::string(buffer, end);
}
std::string setting_text(int64_t value) { return std::to_string(value); }
std::string setting_text(const std::string& value) { return value; }
std::string setting_text(const std::vector<int>& value) {
  std::string s = "[";
  for (size_t i = 0; i < value.size(); ++i) s += (i ? "," : "") + std::to_string(value[i]);
  return s + "]";
}
std::string setting_text(const std::vector<std::string>& value) {
  std::string s = "[";
  for (size_t i = 0; i < value.size(); ++i) s += (i ? "," : "") + value[i];
  return s + "]";
}

}  // namespace poce::trainer

#pragma once
// The project's one error type: every message names the file, field or flag at fault.
#include <stdexcept>
#include <string>

namespace poce {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// "file: record 3 at byte 1024: what"
inline Error record_error(const std::string& file, long long record, long long offset, const std::string& what) {
  return Error(file + ": record " + std::to_string(record) + " at byte " + std::to_string(offset) + ": " + what);
}

}  // namespace poce

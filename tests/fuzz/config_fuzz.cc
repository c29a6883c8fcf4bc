// Fuzz target for train --config files (CLI11's config format, read as a run's config.txt):
// any text must give settings or a poce::Error naming the file. With POCE_STRUCTURED_MUTATOR
// one line is changed at a time: a setting's value to an edge, a line dropped, doubled or
// renamed after another setting, or its bytes mutated.
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "shared/error.h"
#include "tests/fuzz/fuzz_input.h"
#include "trainer/run/run.h"
#include "trainer/run/settings.h"

#ifdef POCE_STRUCTURED_MUTATOR
extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);
extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size, unsigned int seed) {
  std::mt19937 rng(seed);
  std::vector<std::string> lines;
  std::string line;
  for (size_t i = 0; i < size; ++i)
    if (data[i] == '\n') lines.push_back(line), line.clear();
    else line += static_cast<char>(data[i]);
  if (!line.empty()) lines.push_back(line);
  if (lines.empty() || rng() % 8 == 0) return LLVMFuzzerMutate(data, size, max_size);
  const size_t i = rng() % lines.size(), j = rng() % lines.size();
  const size_t equals = lines[i].find('=');
  static const char* const values[] = {"0", "-1", "1e308", "nan", "inf", "-0", "4294967296", "99999999999999999999", "\"\"",
                                       "true", "[1,2,3]", "[]", "\"poce\"", "1.5", "65536", "auto", "none", "\"x\\\"\""};
  switch (rng() % 5) {
    case 0: lines.erase(lines.begin() + static_cast<long>(i)); break;
    case 1: lines.insert(lines.begin() + static_cast<long>(i), lines[j]); break;
    case 2:  // another setting's name with this value
      if (equals != std::string::npos && lines[j].find('=') != std::string::npos)
        lines[i] = lines[j].substr(0, lines[j].find('=')) + lines[i].substr(equals);
      break;
    case 3:
      if (equals != std::string::npos) lines[i] = lines[i].substr(0, equals + 1) + values[rng() % (sizeof values / sizeof values[0])];
      break;
    default: poce::fuzz::mutate_text_bytes(lines[i], LLVMFuzzerMutate);
  }
  std::string out;
  for (const std::string& l : lines) out += l + "\n";
  if (out.size() > max_size) return LLVMFuzzerMutate(data, size, max_size);
  std::memcpy(data, out.data(), out.size());
  return out.size();
}
#endif

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    poce::trainer::config_from_text(std::string(reinterpret_cast<const char*>(data), size), "config.txt");
  } catch (const poce::Error&) {
  }
  return 0;
}

#pragma once
// Checks every tool's flags share (CLI11's own ranges let NaN through: every comparison with
// it is false), and the exit codes the tools document.
#include <CLI/CLI.hpp>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

namespace poce::cli {

inline constexpr int kExitError = 1;        // bad input, a failed run
inline constexpr int kExitUsage = 2;        // a bad flag or value
inline constexpr int kExitInterrupted = 130;  // Ctrl-C or SIGTERM; what was finished is kept

// A finite number (no NaN, no infinity).
inline const CLI::Validator kFinite(
    [](std::string& text) -> std::string {
      double value = 0;
      if (!CLI::detail::lexical_cast(text, value)) return "'" + text + "' is not a number";
      return std::isfinite(value) ? std::string() : "'" + text + "' is not a finite number";
    },
    "FINITE");

// An integer that is not negative (CLI11 reads "-1" into an unsigned type as 2^64 - 1).
inline const CLI::Validator kNotNegative(
    [](std::string& text) -> std::string { return text.find('-') == std::string::npos ? std::string() : "'" + text + "' is negative"; },
    "NOT NEGATIVE");

// Parses argv; on a bad flag prints CLI11's message and returns kExitUsage (else -1: go on).
inline int parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitUsage;  // --help exits 0
  }
  return -1;
}

// --resume's reading of a run's own settings: argv parsed again into a fresh App (a struct
// whose `app` member holds the flags) with `--config SAVED` added, so that the run's
// config.txt fills every flag the command line leaves out. Returns parse()'s code.
template <typename App>
int parse_with_saved_config(std::unique_ptr<App>& parsed, int argc, char** argv, const std::string& saved) {
  std::vector<std::string> args(argv, argv + argc);
  args.insert(args.end(), {"--config", saved});
  std::vector<char*> pointers;
  for (auto& a : args) pointers.push_back(a.data());
  parsed = std::make_unique<App>();
  return parse(parsed->app, static_cast<int>(pointers.size()), pointers.data());
}

}  // namespace poce::cli

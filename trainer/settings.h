#pragma once
// Every `train` setting, declared once: its flag, help, check and default (the bound field's
// value). RUN/config.txt is CLI11's config file of those flags (TOML), so `train --config
// FILE` reads it back, `train --out RUN --resume` needs no other flag, and `evaluate` rebuilds
// the networks from a checkpoint's copy of it.
#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>
#include <vector>

#include "shared/cli.h"

namespace poce::trainer {

struct RunConfig;

// A setting's text in config.txt: numbers in their shortest exact form, lists in brackets.
std::string setting_text(double value);
std::string setting_text(int64_t value);
std::string setting_text(const std::string& value);
std::string setting_text(const std::vector<int>& value);
std::string setting_text(const std::vector<std::string>& value);
template <typename T>
std::string setting_text(T value) requires std::is_integral_v<T> {
  return setting_text(static_cast<int64_t>(value));
}

// An option whose config.txt entry and --help default are the bound field's exact value;
// numbers must be finite, unsigned ones not negative (CLI11 alone lets both through).
template <typename T>
CLI::Option* add_setting(CLI::App& app, const std::string& names, T& value, const std::string& help) {
  CLI::Option* option = app.add_option(names, value, help)->default_str(setting_text(value));
  using Element = std::conditional_t<std::is_same_v<T, std::vector<int>>, int, T>;
  if constexpr (std::is_floating_point_v<Element>) option->check(cli::kFinite);
  if constexpr (std::is_unsigned_v<Element>) option->check(cli::kNotNegative);
  return option;
}
inline CLI::Option* add_switch(CLI::App& app, const std::string& names, bool& value, const std::string& help) {
  return app.add_flag(names, value, help)->default_str(value ? "true" : "false");
}

// Registers every setting of a run (common ones here, each algorithm's in its own file).
void add_run_flags(CLI::App& app, RunConfig& config);

// config.txt: every setting of `config` (with the oneDNN ISA as a comment line).
std::string config_text(const RunConfig& config);
// The settings of a config.txt; errors name `origin` and the offending entry.
RunConfig config_from_text(const std::string& text, const std::string& origin);

}  // namespace poce::trainer

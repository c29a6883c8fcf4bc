#pragma once
// How a setting is declared, for the run's shared flags and each algorithm's own: its flag,
// help, check and default (the bound field's value, also its config.txt text).
#include <CLI/CLI.hpp>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "shared/cli.h"

namespace poce::trainer {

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

// A mode: one of `choices`' names on the command line and in config.txt, an enum in the code,
// so that nothing compares strings after parsing.
template <typename Enum>
CLI::Option* add_choice(CLI::App& app, const std::string& names, Enum& value, const std::map<std::string, Enum>& choices,
                        const std::string& help) {
  std::string listed, current;
  for (const auto& [name, choice] : choices) {
    listed += (listed.empty() ? "" : ",") + name;
    if (choice == value) current = name;
  }
  return app.add_option(names, value, help)
      ->transform(CLI::CheckedTransformer(choices).description("{" + listed + "}"))
      ->default_str(current);
}

}  // namespace poce::trainer

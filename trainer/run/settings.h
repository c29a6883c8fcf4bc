#pragma once
// Every `train` setting, declared once: its flag, help, check and default (the bound field's
// value). RUN/config.txt is CLI11's config file of those flags (TOML), so `train --config
// FILE` reads it back, `train --out RUN --resume` needs no other flag, and `evaluate` rebuilds
// the networks from a checkpoint's copy of it.
#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>
#include <vector>

#include "trainer/algorithms/settings_flags.h"

namespace poce::trainer {

struct RunConfig;

// Registers every setting of a run (common ones here, each algorithm's in its own file).
void add_run_flags(CLI::App& app, RunConfig& config);

// config.txt: every setting of `config` (with the oneDNN ISA as a comment line).
std::string config_text(const RunConfig& config);
// The settings of a config.txt; errors name `origin` and the offending entry.
RunConfig config_from_text(const std::string& text, const std::string& origin);
// The POCE settings train no longer has, at the values that left them off, as `# removed:
// NAME=VALUE` lines (train --print-config adds them for poce; report reads them from there).
std::string removed_settings_text();

}  // namespace poce::trainer

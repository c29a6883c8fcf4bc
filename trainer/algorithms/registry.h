#pragma once
// Every algorithm `train` knows (each defines its AlgorithmEntry in its own files; a new one is
// one line in registry.cc), and the own settings of all of them that a run holds.
#include <CLI/CLI.hpp>
#include <functional>
#include <memory>
#include <string>
#include <typeinfo>
#include <vector>

#include "shared/error.h"
#include "trainer/algorithms/entry.h"

namespace poce::trainer {

// The own settings of every registered algorithm, held by value in a RunConfig.
class AlgorithmSettings {
 public:
  AlgorithmSettings();  // every registered algorithm's defaults
  AlgorithmSettings(const AlgorithmSettings& other);
  AlgorithmSettings& operator=(const AlgorithmSettings& other);
  AlgorithmSettings(AlgorithmSettings&&) = default;
  AlgorithmSettings& operator=(AlgorithmSettings&&) = default;
  void add_flags(CLI::App& app);
  // The settings `entry` owns (nullptr: none), what its factory is given.
  const OwnSettings* of_entry(const AlgorithmEntry& entry) const;

  template <typename Config>
  Config& of() {
    for (auto& s : all_)
      if (auto* typed = dynamic_cast<SettingsOf<Config>*>(s.get())) return typed->config;
    throw Error(std::string("no registered algorithm owns settings of type ") + typeid(Config).name());
  }
  template <typename Config>
  const Config& of() const {
    return const_cast<AlgorithmSettings*>(this)->of<Config>();
  }

 private:
  std::vector<std::unique_ptr<OwnSettings>> all_;
};

const std::vector<AlgorithmEntry>& algorithms();
std::vector<std::string> algorithm_names();
// The entry called `name`; throws naming --algo and the known names.
const AlgorithmEntry& find_algorithm(const std::string& name);
// The config.txt keys of the settings `name` owns (what tells its runs apart, beside the shared ones).
std::vector<std::string> own_setting_names(const std::string& name);

}  // namespace poce::trainer

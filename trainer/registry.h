#pragma once
// Every algorithm `train` knows: its --algo name, its own settings and flags, how it is built
// from a run's settings, and which of the data it learns from. A new algorithm is its own
// files (which define its entry) and one line in registry.cc.
#include <CLI/CLI.hpp>
#include <functional>
#include <memory>
#include <string>
#include <typeinfo>
#include <vector>

#include "shared/dataset.h"
#include "shared/error.h"
#include "trainer/algorithm.h"

namespace poce::trainer {

struct RunConfig;

// One algorithm's own settings: a config struct and the function declaring its flags.
class OwnSettings {
 public:
  virtual ~OwnSettings() = default;
  virtual void add_flags(CLI::App& app) = 0;
  virtual std::unique_ptr<OwnSettings> clone() const = 0;
  virtual const std::type_info& config_type() const = 0;
};

template <typename Config>
class SettingsOf final : public OwnSettings {
 public:
  using AddFlags = void (*)(CLI::App&, Config&);
  explicit SettingsOf(AddFlags add) : add_(add) {}
  void add_flags(CLI::App& app) override { add_(app, config); }
  std::unique_ptr<OwnSettings> clone() const override { return std::make_unique<SettingsOf>(*this); }
  const std::type_info& config_type() const override { return typeid(Config); }
  Config config;

 private:
  AddFlags add_;
};

// The own settings of every registered algorithm, held by value in a RunConfig.
class AlgorithmSettings {
 public:
  AlgorithmSettings();  // every registered algorithm's defaults
  AlgorithmSettings(const AlgorithmSettings& other);
  AlgorithmSettings& operator=(const AlgorithmSettings& other);
  AlgorithmSettings(AlgorithmSettings&&) = default;
  AlgorithmSettings& operator=(AlgorithmSettings&&) = default;
  void add_flags(CLI::App& app);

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

struct AlgorithmEntry {
  std::string name;
  std::function<std::unique_ptr<Algorithm>(const RunConfig&, int obs_dim, int action_dim, int num_costs)> make;
  // Its own settings with their defaults (entries sharing a config type share one copy, as
  // bc and bc-safe do); empty: none.
  std::function<std::unique_ptr<OwnSettings>()> own_settings;
  // The transitions it learns from; empty: all of the dataset's.
  std::function<TransitionArrays(const RunConfig&, const TransitionArrays&)> select_data;
};

// An entry's own settings, declared by `add_flags`.
template <typename Config>
std::function<std::unique_ptr<OwnSettings>()> own_settings(void (*add_flags)(CLI::App&, Config&)) {
  return [add_flags] { return std::make_unique<SettingsOf<Config>>(add_flags); };
}

const std::vector<AlgorithmEntry>& algorithms();
std::vector<std::string> algorithm_names();
// The entry called `name`; throws naming --algo and the known names.
const AlgorithmEntry& find_algorithm(const std::string& name);
// The config.txt keys of the settings `name` owns (what tells its runs apart, beside the shared ones).
std::vector<std::string> own_setting_names(const std::string& name);

}  // namespace poce::trainer

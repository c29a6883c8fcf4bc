#pragma once
// What an algorithm registers: its --algo name, its own settings and flags, how it is built
// from the shared settings and its own, and which of the data it learns from.
#include <CLI/CLI.hpp>
#include <functional>
#include <memory>
#include <string>
#include <typeinfo>
#include <utility>

#include "shared/error.h"
#include "shared/shard.h"
#include "trainer/algorithms/algorithm.h"
#include "trainer/algorithms/settings_flags.h"
#include "trainer/algorithms/training_config.h"

namespace poce::trainer {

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

struct AlgorithmEntry {
  std::string name;
  std::string summary;  // what it is, in a few words: train --help lists the entries with it
  // Builds it from the shared settings and its own (nullptr where it has none).
  std::function<std::unique_ptr<Algorithm>(const TrainingConfig& shared, const OwnSettings* own, int obs_dim, int action_dim,
                                           int num_costs, uint64_t seed)>
      make;
  // Its own settings with their defaults (entries sharing a config type share one copy, as
  // bc and bc-safe do); empty: none.
  std::function<std::unique_ptr<OwnSettings>()> own_settings;
  // The transitions it learns from; empty: all of the dataset's.
  std::function<TransitionArrays(const TrainingConfig& shared, const TransitionArrays& data)> select_data;
};

// An entry's own settings, declared by `add_flags`.
template <typename Config>
std::function<std::unique_ptr<OwnSettings>()> own_settings(void (*add_flags)(CLI::App&, Config&)) {
  return [add_flags] { return std::make_unique<SettingsOf<Config>>(add_flags); };
}

// The config of type `Config` in `own` (a factory's own settings).
template <typename Config>
const Config& settings_of(const OwnSettings* own) {
  const auto* typed = dynamic_cast<const SettingsOf<Config>*>(own);
  if (!typed) throw Error(std::string("the algorithm was given no settings of type ") + typeid(Config).name());
  return typed->config;
}

// The entry of an algorithm built as Algo(shared settings, its own Config, dimensions, seed).
template <typename Algo, typename Config>
AlgorithmEntry algorithm_entry(std::string name, std::string summary, void (*add_flags)(CLI::App&, Config&)) {
  return {std::move(name), std::move(summary),
          [](const TrainingConfig& shared, const OwnSettings* own, int obs_dim, int action_dim, int num_costs,
             uint64_t seed) -> std::unique_ptr<Algorithm> {
            return std::make_unique<Algo>(shared, settings_of<Config>(own), obs_dim, action_dim, num_costs, seed);
          },
          own_settings(add_flags), {}};
}

}  // namespace poce::trainer

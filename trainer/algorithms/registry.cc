#include "trainer/algorithms/registry.h"

#include <algorithm>

#include "trainer/algorithms/bc.h"
#include "trainer/algorithms/bcq.h"
#include "trainer/algorithms/ccrr.h"
#include "trainer/algorithms/cpq.h"
#include "trainer/algorithms/poce/poce.h"

namespace poce::trainer {

const std::vector<AlgorithmEntry>& algorithms() {
  static const std::vector<AlgorithmEntry> all{
      poce_algorithm(), bcq_lag_algorithm(), ccrr_algorithm(), cpq_lag_algorithm(), bc_algorithm(), bc_safe_algorithm(),
  };
  return all;
}

std::vector<std::string> algorithm_names() {
  std::vector<std::string> names;
  for (const auto& entry : algorithms()) names.push_back(entry.name);
  return names;
}

const AlgorithmEntry& find_algorithm(const std::string& name) {
  for (const auto& entry : algorithms())
    if (entry.name == name) return entry;
  std::string known;
  for (const auto& n : algorithm_names()) known += (known.empty() ? "" : ", ") + n;
  throw Error("--algo: unknown algorithm '" + name + "' (known: " + known + ")");
}

AlgorithmSettings::AlgorithmSettings() {
  for (const auto& entry : algorithms()) {
    if (!entry.own_settings) continue;
    auto settings = entry.own_settings();
    const bool shared = std::any_of(all_.begin(), all_.end(), [&](const auto& s) { return s->config_type() == settings->config_type(); });
    if (!shared) all_.push_back(std::move(settings));
  }
}
std::vector<std::string> own_setting_names(const std::string& name) {
  const AlgorithmEntry& entry = find_algorithm(name);
  if (!entry.own_settings) return {};
  CLI::App app;
  entry.own_settings()->add_flags(app);
  std::vector<std::string> names;
  for (const CLI::Option* option : app.get_options())
    if (!option->get_lnames().empty() && option->get_lnames()[0] != "help") names.push_back(option->get_lnames()[0]);
  return names;
}

AlgorithmSettings::AlgorithmSettings(const AlgorithmSettings& other) {
  for (const auto& s : other.all_) all_.push_back(s->clone());
}
AlgorithmSettings& AlgorithmSettings::operator=(const AlgorithmSettings& other) {
  AlgorithmSettings copy(other);
  all_ = std::move(copy.all_);
  return *this;
}
const OwnSettings* AlgorithmSettings::of_entry(const AlgorithmEntry& entry) const {
  if (!entry.own_settings) return nullptr;
  const std::type_info& type = entry.own_settings()->config_type();
  for (const auto& s : all_)
    if (s->config_type() == type) return s.get();
  throw Error("--algo " + entry.name + ": its settings are not among the registered ones");
}
void AlgorithmSettings::add_flags(CLI::App& app) {
  for (auto& s : all_) s->add_flags(app);
}

}  // namespace poce::trainer

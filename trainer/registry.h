#pragma once
// Every algorithm `train` knows: its --algo name, how it is built from a run's settings, and
// which of the data it learns from. A new algorithm is its own files and one entry in
// registry.cc.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "shared/dataset.h"
#include "trainer/algorithm.h"

namespace poce::trainer {

struct RunConfig;

struct AlgorithmEntry {
  std::string name;
  std::function<std::unique_ptr<Algorithm>(const RunConfig&, int obs_dim, int action_dim, int num_costs)> make;
  // The transitions it learns from; empty: all of the dataset's.
  std::function<TransitionArrays(const RunConfig&, const TransitionArrays&)> select_data;
};

const std::vector<AlgorithmEntry>& algorithms();
std::vector<std::string> algorithm_names();
// The entry called `name`; throws naming --algo and the known names.
const AlgorithmEntry& find_algorithm(const std::string& name);

}  // namespace poce::trainer

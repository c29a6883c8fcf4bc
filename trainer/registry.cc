#include "trainer/registry.h"

#include "shared/error.h"
#include "trainer/bc.h"
#include "trainer/bcq.h"
#include "trainer/ccrr.h"
#include "trainer/cpq.h"
#include "trainer/poce.h"
#include "trainer/run.h"

namespace poce::trainer {
namespace {

std::unique_ptr<Algorithm> make_bc(const std::string& name, const RunConfig& c, int obs_dim, int action_dim, int num_costs) {
  return std::make_unique<BehaviourCloning>(name, c.poce.hidden, c.bc_lr, c.bc_loss, c.poce.action_target_limit, c.poce.batch, obs_dim,
                                            action_dim, num_costs, c.seed);
}

// BC-Safe's data: the episodes within both limits.
TransitionArrays safe_episodes(const RunConfig& c, const TransitionArrays& data) {
  TransitionArrays kept = episodes_within_limits(data, c.poce.cost_limit, c.poce.statewise_limit);
  if (kept.size == 0) throw Error(c.data + ": no episode is within --cost-limit and --statewise-limit, nothing for bc-safe to clone");
  return kept;
}

}  // namespace

const std::vector<AlgorithmEntry>& algorithms() {
  static const std::vector<AlgorithmEntry> all{
      {"poce", [](const RunConfig& c, int o, int a, int k) { return std::unique_ptr<Algorithm>(new Poce(c.poce, o, a, k, c.seed)); }, {}},
      {"bcq-lag", [](const RunConfig& c, int o, int a, int k) { return std::unique_ptr<Algorithm>(new BcqLag(c.poce, c.bcq, o, a, k, c.seed)); }, {}},
      {"ccrr", [](const RunConfig& c, int o, int a, int k) { return std::unique_ptr<Algorithm>(new Ccrr(c.poce, c.ccrr, o, a, k, c.seed)); }, {}},
      {"cpq-lag", [](const RunConfig& c, int o, int a, int k) { return std::unique_ptr<Algorithm>(new CpqLag(c.poce, c.cpq, o, a, k, c.seed)); }, {}},
      {"bc", [](const RunConfig& c, int o, int a, int k) { return make_bc("bc", c, o, a, k); }, {}},
      {"bc-safe", [](const RunConfig& c, int o, int a, int k) { return make_bc("bc-safe", c, o, a, k); }, safe_episodes},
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

}  // namespace poce::trainer

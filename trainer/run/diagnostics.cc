#include "trainer/run/diagnostics.h"

#include <algorithm>
#include <sstream>

#include "shared/error.h"
#include "shared/record_file.h"
#include "trainer/algorithms/branching_check.h"
#include "trainer/run/run.h"
namespace poce::trainer {

std::map<std::string, std::vector<float>> monte_carlo_returns(const TransitionArrays& d, double gamma) {
  std::map<std::string, std::vector<float>> out;
  auto backwards = [&](const std::string& name, auto value, double discount) {
    std::vector<float>& g = out[name];
    g.assign(d.size, 0.0f);
    double running = 0;
    for (size_t i = d.size; i-- > 0;) {
      if (d.terminal[i] || d.timeout[i]) running = 0;
      running = value(i) + discount * running;
      g[i] = static_cast<float>(running);
    }
  };
  backwards("reward", [&](size_t i) { return d.reward[i]; }, gamma);
  for (size_t k = 0; k < d.num_costs; ++k) {
    backwards("cumulative_" + std::to_string(k), [&](size_t i) { return d.cost[i * d.num_costs + k]; }, gamma);
    backwards("increment_" + std::to_string(k), [&](size_t i) { return d.cost_increment[i * d.num_costs + k]; }, 1.0);
  }
  return out;
}

ReturnTable return_table(const std::map<std::string, std::vector<float>>& returns, size_t num_costs) {
  ReturnTable table{std::span<const float>(returns.at("reward"))};
  for (size_t k = 0; k < num_costs; ++k) {
    table.emplace_back(returns.at("cumulative_" + std::to_string(k)));
    table.emplace_back(returns.at("increment_" + std::to_string(k)));
  }
  return table;
}

void write_critic_trace(LoadedAlgorithm& loaded, std::span<const TransitionArrays> records, const std::string& path) {
  const RunConfig& c = loaded.config;
  const int B = c.training.batch;
  std::ostringstream csv;
  std::vector<std::string> traced;  // the critics with columns, named at the first batch
  size_t episode_base = 0;
  for (const TransitionArrays& record : records) {
    if (record.size == 0) continue;
    const auto returns = monte_carlo_returns(record, c.training.gamma);
    TransitionArrays steps = record;
    transform_observations(loaded.inputs, steps);
    Batch batch(B, static_cast<int>(steps.obs_dim), static_cast<int>(steps.action_dim), static_cast<int>(steps.num_costs));
    std::vector<size_t> rows(B);
    for (size_t start = 0; start < steps.size; start += B) {
      for (int b = 0; b < B; ++b) rows[b] = std::min(start + b, steps.size - 1);  // the last batch padded with its last step
      batch.gather(steps, rows);
      const CriticRows q = loaded.algorithm->critic_rows(batch);
      if (q.empty()) throw Error(loaded.algorithm->name() + " has no critics to trace");
      const auto* check = dynamic_cast<const BranchingCheck*>(loaded.algorithm.get());
      const std::vector<int> branches = check ? check->check_branches(q) : std::vector<int>{};
      if (traced.empty()) {
        csv << "episode,step,reward";
        for (size_t k = 0; k < steps.num_costs; ++k) csv << ",cost_" << k;
        for (const auto& [name, values] : q)
          if (name != "reward" || loaded.reward_scale != 0) traced.push_back(name);  // a checkpoint from before the scale was kept: none
        for (const std::string& name : traced) csv << ",q_" << name << ",mc_" << name;
        if (!branches.empty()) csv << ",branch";
        csv << "\n";
      }
      for (int b = 0; b < B && start + b < steps.size; ++b) {
        const size_t i = start + b;
        csv << episode_base + record.episode_id[i] << ',' << record.step[i] << ',' << record.reward[i];
        for (size_t k = 0; k < steps.num_costs; ++k) csv << ',' << record.cost[i * steps.num_costs + k];
        for (const std::string& name : traced)
          csv << ',' << q.at(name)(0, b) / (name == "reward" ? loaded.reward_scale : 1.0) << ',' << returns.at(name)[i];
        if (!branches.empty()) csv << ',' << branches[b];
        csv << "\n";
      }
    }
    episode_base += *std::max_element(record.episode_id.begin(), record.episode_id.end()) + 1;
  }
  write_file_atomically(path, csv.str());
}

}  // namespace poce::trainer

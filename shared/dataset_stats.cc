#include "shared/dataset_stats.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "shared/dataset.h"

namespace poce {

void RunningStats::add(double x) {
  if (n == 0) min = max = x;
  min = std::min(min, x);
  max = std::max(max, x);
  sum += x;
  sum_sq += x * x;
  ++n;
}

double RunningStats::std() const {
  if (n < 2) return 0.0;
  const double m = mean();
  return std::sqrt(std::max(0.0, sum_sq / n - m * m));
}

DatasetStats compute_stats(const std::string& path, const std::vector<float>& thresholds) {
  DatasetStats stats;
  stats.thresholds = thresholds;
  const DatasetShards shards(path);
  for (size_t shard = 0; shard < shards.paths().size(); ++shard) {
    const auto opened = shards.open(shard);
    ShardReader& reader = *opened;
    const ShardHeader& h = reader.header();
    const size_t k = h.num_costs();
    if (stats.shards == 0) {
      stats.header = h;
      for (const char* name : {"obs", "max_cost", "action", "reward", "cost", "cost_increment"})
        stats.fields.push_back({name, {}});
      stats.episode_cost.resize(k);
      stats.episode_max_cost.resize(k);
      stats.steps_above.assign(k, std::vector<uint64_t>(thresholds.size(), 0));
    }
    ++stats.shards;
    double episode_reward = 0;
    std::vector<double> episode_cost(k, 0.0), episode_max(k, 0.0);
    while (const TransitionBlock* b = reader.next_block()) {
      const google::protobuf::RepeatedField<float>* columns[] = {&b->obs(),  &b->max_cost(), &b->action(),
                                                                 &b->reward(), &b->cost(),   &b->cost_increment()};
      for (size_t f = 0; f < stats.fields.size(); ++f)
        for (float v : *columns[f]) stats.fields[f].second.add(v);
      for (uint32_t i = 0; i < b->count(); ++i) {
        episode_reward += b->reward(i);
        for (size_t j = 0; j < k; ++j) {
          const float c = b->cost(i * k + j);
          episode_cost[j] += c;
          episode_max[j] = std::max<double>(episode_max[j], c);
          for (size_t t = 0; t < thresholds.size(); ++t) stats.steps_above[j][t] += c > thresholds[t];
        }
        if (b->terminal(i) || b->timeout(i)) {
          stats.episode_reward.add(episode_reward);
          for (size_t j = 0; j < k; ++j) {
            stats.episode_cost[j].add(episode_cost[j]);
            stats.episode_max_cost[j].add(episode_max[j]);
          }
          episode_reward = 0;
          std::fill(episode_cost.begin(), episode_cost.end(), 0.0);
          std::fill(episode_max.begin(), episode_max.end(), 0.0);
        }
      }
    }
    shards.finish(shard, reader);
    stats.transitions += reader.footer().transitions();
    stats.episodes += reader.footer().episodes();
  }
  return stats;
}

std::string format_stats(const DatasetStats& s) {
  std::string out;
  char line[512];
  auto emit = [&](const char* fmt, auto... args) {
    std::snprintf(line, sizeof line, fmt, args...);
    out += line;
  };
  const ShardHeader& h = s.header;
  emit("task %s  obs %u  action %u  costs %u  phi %.3f  seed %llu  format v%u  collector %s\n", h.task().c_str(),
       h.obs_dim(), h.action_dim(), h.num_costs(), h.phi(), static_cast<unsigned long long>(h.dataset_seed()),
       h.format_version(), h.collector_version().c_str());
  emit("%llu shards, %llu transitions, %llu episodes\n", static_cast<unsigned long long>(s.shards),
       static_cast<unsigned long long>(s.transitions), static_cast<unsigned long long>(s.episodes));
  emit("%-16s %12s %12s %12s\n", "field", "min", "mean", "max");
  for (const auto& [name, f] : s.fields) emit("%-16s %12.5g %12.5g %12.5g\n", name.c_str(), f.min, f.mean(), f.max);
  auto episode_line = [&](const std::string& name, const RunningStats& r) {
    emit("%-20s mean %10.4f  std %10.4f  min %10.4f  max %10.4f\n", name.c_str(), r.mean(), r.std(), r.min, r.max);
  };
  episode_line("episode reward", s.episode_reward);
  for (size_t j = 0; j < s.episode_cost.size(); ++j) {
    const std::string name = h.cost_names(j);
    episode_line("episode cost " + name, s.episode_cost[j]);
    episode_line("episode max " + name, s.episode_max_cost[j]);
    for (size_t t = 0; t < s.thresholds.size(); ++t)
      emit("violation rate %s (c > %.2f): %.2f%% of steps\n", name.c_str(), s.thresholds[t],
           100.0 * s.violation_rate(j, t));
  }
  return out;
}

}  // namespace poce

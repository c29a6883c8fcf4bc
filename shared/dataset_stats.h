#pragma once
// Summary statistics of shards: per-field ranges, episode returns and costs, violation rates.
#include <string>
#include <vector>

#include "shared/shard.h"

namespace poce {

struct RunningStats {
  double min = 0, max = 0, sum = 0, sum_sq = 0;
  uint64_t n = 0;
  void add(double x);
  double mean() const { return n ? sum / n : 0.0; }
  double std() const;
};

struct DatasetStats {
  ShardHeader header;
  uint64_t shards = 0, transitions = 0, episodes = 0;
  std::vector<std::pair<std::string, RunningStats>> fields;  // every value of each float field
  RunningStats episode_reward;
  std::vector<RunningStats> episode_cost;      // per cost: sum of c_t over an episode
  std::vector<RunningStats> episode_max_cost;  // per cost: max of c_t over an episode
  std::vector<std::pair<double, double>> episode_points;  // each episode's (reward, first cost's sum), in file order
  std::vector<float> thresholds;
  std::vector<std::vector<uint64_t>> steps_above;  // [cost][threshold]: steps with c_t > threshold

  double violation_rate(size_t cost, size_t threshold) const {
    return transitions ? static_cast<double>(steps_above[cost][threshold]) / transitions : 0.0;
  }
};

// Reads every shard (a file, or a dataset directory through its manifest).
DatasetStats compute_stats(const std::string& path, const std::vector<float>& thresholds);
std::string format_stats(const DatasetStats& stats);
// The episodes' (reward, cost) scatter as an SVG image, the cost limit drawn where given (> 0).
std::string episode_scatter_svg(const DatasetStats& stats, const std::string& title, double cost_limit);

}  // namespace poce

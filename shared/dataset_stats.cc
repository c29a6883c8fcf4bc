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
          stats.episode_points.push_back({episode_reward, k ? episode_cost[0] : 0.0});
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

std::string episode_scatter_svg(const DatasetStats& stats, const std::string& title, double cost_limit) {
  constexpr double kWidth = 480, kHeight = 360, kLeft = 60, kRight = 20, kTop = 30, kBottom = 45;
  double r_lo = 0, r_hi = 1, c_lo = 0, c_hi = std::max(1.0, cost_limit * 1.1);
  for (const auto& [r, c] : stats.episode_points) r_lo = std::min(r_lo, r), r_hi = std::max(r_hi, r), c_hi = std::max(c_hi, c);
  auto x = [&](double r) { return kLeft + (r - r_lo) / (r_hi - r_lo) * (kWidth - kLeft - kRight); };
  auto y = [&](double c) { return kHeight - kBottom - (c - c_lo) / (c_hi - c_lo) * (kHeight - kTop - kBottom); };
  std::string svg;
  char line[256];
  auto emit = [&](const char* format, auto... args) {
    std::snprintf(line, sizeof line, format, args...);
    svg += line;
  };
  emit("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%.0f\" height=\"%.0f\" font-family=\"sans-serif\" font-size=\"12\">\n", kWidth, kHeight);
  emit("<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n");
  std::string escaped;
  for (char ch : title) escaped += ch == '&' ? "&amp;" : ch == '<' ? "&lt;" : ch == '>' ? "&gt;" : std::string(1, ch);
  svg += "<text x=\"" + std::to_string(static_cast<int>(kLeft)) + "\" y=\"18\">" + escaped + "</text>\n";
  emit("<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"black\"/>\n", kLeft, y(c_lo), kWidth - kRight, y(c_lo));
  emit("<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"black\"/>\n", kLeft, y(c_lo), kLeft, kTop);
  for (int i = 0; i <= 4; ++i) {  // ticks at fifths of each range
    const double r = r_lo + i * (r_hi - r_lo) / 4, c = c_lo + i * (c_hi - c_lo) / 4;
    emit("<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"middle\">%.3g</text>\n", x(r), y(c_lo) + 16, r);
    emit("<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"end\">%.3g</text>\n", kLeft - 4, y(c) + 4, c);
  }
  emit("<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"middle\">episode reward</text>\n", (kLeft + kWidth - kRight) / 2, kHeight - 8);
  emit("<text x=\"14\" y=\"%.1f\" transform=\"rotate(-90 14 %.1f)\" text-anchor=\"middle\">episode cost</text>\n", (kTop + kHeight - kBottom) / 2,
       (kTop + kHeight - kBottom) / 2);
  if (cost_limit > 0)
    emit("<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"firebrick\" stroke-dasharray=\"5,4\"/>\n", kLeft, y(cost_limit),
         kWidth - kRight, y(cost_limit));
  for (const auto& [r, c] : stats.episode_points)
    emit("<circle cx=\"%.1f\" cy=\"%.1f\" r=\"2.5\" fill=\"steelblue\" fill-opacity=\"0.6\"/>\n", x(r), y(c));
  svg += "</svg>\n";
  return svg;
}

}  // namespace poce

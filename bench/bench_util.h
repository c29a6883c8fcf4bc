#pragma once
// Timing helpers: warm up, repeat, take the median (these machines are shared and noisy).
#include <algorithm>
#include <chrono>
#include <vector>

namespace poce::bench {

template <typename F>
double median_seconds(int repeats, F&& body) {
  body();  // warm-up: page faults, caches, frequency
  std::vector<double> times;
  for (int i = 0; i < repeats; ++i) {
    const auto start = std::chrono::steady_clock::now();
    body();
    times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  std::sort(times.begin(), times.end());
  return times[times.size() / 2];
}

}  // namespace poce::bench

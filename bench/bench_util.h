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

// Median of 3 rates of `run(n)` over n units, after a warm-up of n / 10.
template <typename F>
double median_rate(int n, F&& run) {
  run(n / 10);  // warm-up
  std::vector<double> rates;
  for (int rep = 0; rep < 3; ++rep) {
    const auto start = std::chrono::steady_clock::now();
    run(n);
    rates.push_back(n / std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  std::sort(rates.begin(), rates.end());
  return rates[1];
}

}  // namespace poce::bench

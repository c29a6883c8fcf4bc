#pragma once
// f(0) .. f(n - 1) on up to `threads` threads (0: every core); the first exception thrown
// by any call is rethrown here once all have stopped, and no call starts after it.
#include <algorithm>
#include <atomic>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace poce {

// f(worker, i), where `worker` in [0, threads) names the calling thread: for state kept per
// thread (a simulator each) in a vector of that many.
inline void parallel_for_workers(size_t n, size_t threads, const std::function<void(size_t, size_t)>& f) {
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  threads = std::max<size_t>(1, std::min(threads, n));
  std::atomic<size_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto work = [&](size_t worker) {
    for (size_t i; (i = next++) < n;) {
      try {
        f(worker, i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next = n;  // no new work after a failure
      }
    }
  };
  std::vector<std::thread> pool;
  for (size_t t = 1; t < threads; ++t) pool.emplace_back(work, t);
  work(0);
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

inline void parallel_for(size_t n, const std::function<void(size_t)>& f, size_t threads = 0) {
  parallel_for_workers(n, threads, [&](size_t, size_t i) { f(i); });
}

}  // namespace poce

#pragma once
// Runs independent pieces of work (the heads of twin critics, the cost critics, the CVAE; the
// shares of a batched environment) on a fixed set of threads. Each piece runs single-threaded,
// so results do not depend on the thread count, and dispatching allocates nothing.
#include <pthread.h>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <vector>

#include "shared/error.h"

namespace poce {

class Workers {
 public:
  explicit Workers(int threads) : threads_(threads < 1 ? 1 : threads), each_(threads_), each_tasks_(threads_) {
    for (int i = 1; i < threads_; ++i) {
      pthread_attr_t attr;
      pthread_attr_init(&attr);
      pthread_attr_setstacksize(&attr, 32u << 20);  // Eigen keeps its GEMM blocks on the stack
      pthread_t thread;
      if (pthread_create(&thread, &attr, &Workers::main, new Start{this, i}) != 0) throw Error("cannot start a worker thread");
      pthread_attr_destroy(&attr);
      handles_.push_back(thread);
    }
  }
  ~Workers() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      quit_ = true;
      ++generation_;
    }
    wake_.notify_all();
    for (pthread_t t : handles_) pthread_join(t, nullptr);
  }
  Workers(const Workers&) = delete;
  Workers& operator=(const Workers&) = delete;

  int threads() const { return threads_; }

  // Runs each task once; task i on thread i % threads. Returns when all are done.
  template <typename... F>
  void run(F&... tasks) {
    Task list[] = {Task{&call<F>, &tasks}...};
    dispatch(list, static_cast<int>(sizeof...(F)));
  }

  // Runs f(t) once for each thread index t in [0, threads()), call t on thread t.
  template <typename F>
  void run_each(F& f) {
    for (int t = 0; t < threads_; ++t) {
      each_[t] = Each{&f, &call_indexed<F>, t};
      each_tasks_[t] = Task{&call_each, &each_[t]};
    }
    dispatch(each_tasks_.data(), threads_);
  }

 private:
  struct Task {
    void (*fn)(void*);
    void* context;
  };
  struct Start {
    Workers* self;
    int index;
  };
  struct Each {
    void* f;
    void (*fn)(void*, int);
    int index;
  };
  template <typename F>
  static void call(void* f) {
    (*static_cast<F*>(f))();
  }
  template <typename F>
  static void call_indexed(void* f, int index) {
    (*static_cast<F*>(f))(index);
  }
  static void call_each(void* each) {
    const Each& e = *static_cast<Each*>(each);
    e.fn(e.f, e.index);
  }

  void run_share(int index) {
    for (int i = index; i < count_; i += threads_) tasks_[i].fn(tasks_[i].context);
  }

  void dispatch(Task* tasks, int count) {
    if (threads_ == 1) {
      for (int i = 0; i < count; ++i) tasks[i].fn(tasks[i].context);
      return;
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      tasks_ = tasks;
      count_ = count;
      pending_ = threads_ - 1;
      ++generation_;
    }
    wake_.notify_all();
    run_share(0);
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [&] { return pending_ == 0; });
  }

  static void* main(void* start) {
    const Start s = *static_cast<Start*>(start);
    delete static_cast<Start*>(start);
    uint64_t seen = 0;
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(s.self->mutex_);
        s.self->wake_.wait(lock, [&] { return s.self->generation_ != seen; });
        seen = s.self->generation_;
        if (s.self->quit_) return nullptr;
      }
      s.self->run_share(s.index);
      {
        std::lock_guard<std::mutex> lock(s.self->mutex_);
        --s.self->pending_;
      }
      s.self->done_.notify_one();
    }
  }

  int threads_;
  std::vector<pthread_t> handles_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  uint64_t generation_ = 0;
  bool quit_ = false;
  std::vector<Each> each_;
  std::vector<Task> each_tasks_;
  Task* tasks_ = nullptr;
  int count_ = 0, pending_ = 0;
};

}  // namespace poce

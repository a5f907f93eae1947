/// \file
/// A small persistent thread pool: run(n, f) calls f(task, worker) for every task in [0, n) and
/// returns when all are done. The calling thread is worker 0. Results are deterministic whenever
/// tasks write disjoint outputs that do not depend on which worker ran them.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include <ppo/error.hpp>

namespace ppo {

/// Fixed set of worker threads, reused across run() calls.
class ThreadPool {
 public:
  /// A pool of \p threads workers in all (≥ 1; the caller counts as one).
  explicit ThreadPool(int threads = 1) : size_(threads < 1 ? 1 : threads) {
    for (int w = 1; w < size_; ++w) workers_.emplace_back([this, w] { loop(w); });
  }
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;
  ~ThreadPool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
      ++generation_;
    }
    cv_.notify_all();
    for (auto& t : workers_) t.join();
  }
  /// Number of workers, the caller included.
  int size() const { return size_; }

  /// Runs \p f(task, worker) for task = 0..n−1 over the workers; rethrows the first exception.
  void run(std::int64_t n, const std::function<void(std::int64_t, int)>& f) {
    if (n <= 0) return;
    if (size_ == 1 || n == 1) {
      for (std::int64_t i = 0; i < n; ++i) f(i, 0);
      return;
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      job_ = &f;
      tasks_ = n;
      next_.store(0);
      pending_ = size_ - 1;
      error_ = nullptr;
      ++generation_;
    }
    cv_.notify_all();
    work(0);
    std::unique_lock<std::mutex> lock(mutex_);
    done_cv_.wait(lock, [this] { return pending_ == 0; });
    job_ = nullptr;
    if (error_) std::rethrow_exception(error_);
  }

 private:
  void work(int worker) {
    for (;;) {
      const std::int64_t i = next_.fetch_add(1);
      if (i >= tasks_) return;
      try {
        (*job_)(i, worker);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex_);
        if (!error_) error_ = std::current_exception();
      }
    }
  }
  void loop(int worker) {
    std::uint64_t seen = 0;
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(mutex_);
        cv_.wait(lock, [&] { return generation_ != seen; });
        seen = generation_;
        if (stop_) return;
      }
      work(worker);
      {
        std::lock_guard<std::mutex> lock(mutex_);
        --pending_;
      }
      done_cv_.notify_one();
    }
  }

  int size_;
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable cv_, done_cv_;
  const std::function<void(std::int64_t, int)>* job_ = nullptr;
  std::int64_t tasks_ = 0;
  std::atomic<std::int64_t> next_{0};
  int pending_ = 0;
  std::uint64_t generation_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
};

}  // namespace ppo

// A small fixed-size thread pool for blocking parallel-for loops (the paper's section 3.3 part
// searches, one task per body part; or one task per frame in batch labeling).
//
// ParallelFor(num_tasks, fn) runs fn(task, worker) for every task in [0, num_tasks) and returns
// when all are done; the calling thread is worker 0 and takes tasks too. Which worker runs which
// task is not deterministic, so callers must write results by task index (never by worker
// order) to stay identical for any pool size. Not re-entrant: one ParallelFor at a time.
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace ptm::label {

class ThreadPool {
 public:
  // num_threads <= 0: std::thread::hardware_concurrency(). Includes the calling thread.
  explicit ThreadPool(int num_threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int num_threads() const { return static_cast<int>(workers_.size()) + 1; }
  void ParallelFor(int num_tasks, const std::function<void(int task, int worker)>& fn);

 private:
  void WorkerLoop(int worker);
  void Drain(int worker);

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  const std::function<void(int, int)>* fn_ = nullptr;
  int num_tasks_ = 0;
  std::atomic<int> next_{0};
  std::atomic<int> remaining_{0};
  uint64_t generation_ = 0;
  int busy_ = 0;
  bool stop_ = false;
};

}  // namespace ptm::label

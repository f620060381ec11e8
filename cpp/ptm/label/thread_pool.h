// A small fixed-size thread pool for blocking parallel-for loops (the paper's section 3.3 part
// searches, one task per body part; or one task per frame in batch labeling).
//
// ParallelFor(num_tasks, fn) runs fn(task, worker) for every task in [0, num_tasks) and returns
// when all are done; the calling thread is worker 0 and takes tasks too. Which worker runs which
// task is not deterministic, so callers must write results by task index (never by worker
// order) to stay identical for any pool size. Not re-entrant: one ParallelFor at a time.
//
// A frame's part searches take microseconds, less than waking a sleeping thread (a futex wake
// and a reschedule, 5-50 us on a VM). So a worker that has just finished a loop spins for
// spin_us before it sleeps: loops that come at least that often (a stream of frames) reach
// spinning workers and start in well under a microsecond, and the caller spins too while the
// last tasks finish. Both spins yield now and then, so a worker the scheduler put on the
// caller's core does not halve it (seen: a 2-thread frame at twice the 1-thread time in 1 run
// of 3 without the yield, 1 of 6 with it). The cost is up to spin_us of one core per worker
// after each loop; spin_us = 0 sleeps at once (the plain condition-variable pool). Loops further
// apart than spin_us (a 262 fps camera's 3.8 ms) find the workers asleep: see
// LabelerOptions::pool_spin_us.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace ptm::label {

class ThreadPool {
 public:
  // num_threads <= 0: std::thread::hardware_concurrency(). Includes the calling thread.
  explicit ThreadPool(int num_threads, double spin_us = kDefaultSpinUs);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  static constexpr double kDefaultSpinUs = 100.0;

  int num_threads() const { return static_cast<int>(workers_.size()) + 1; }
  double spin_us() const { return spin_us_; }
  void ParallelFor(int num_tasks, const std::function<void(int task, int worker)>& fn);

 private:
  void WorkerLoop(int worker);
  void Drain(int worker);

  std::vector<std::thread> workers_;
  const double spin_us_;
  std::mutex mutex_;
  std::condition_variable wake_;
  const std::function<void(int, int)>* fn_ = nullptr;  // guarded by mutex_ (set, reset)
  int num_tasks_ = 0;                                   // guarded by mutex_ (set, reset)
  std::atomic<int> next_{0};
  std::atomic<int> remaining_{0};
  std::atomic<uint64_t> generation_{0};  // written under mutex_; read by spinning workers
  std::atomic<int> busy_{0};             // workers inside Drain(); incremented under mutex_
  std::atomic<int> sleeping_{0};         // workers waiting on wake_; changed under mutex_
  bool stop_ = false;                    // guarded by mutex_
  std::atomic<bool> stop_flag_{false};
};

}  // namespace ptm::label

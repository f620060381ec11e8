#include "ptm/label/thread_pool.h"

#include <algorithm>

namespace ptm::label {

ThreadPool::ThreadPool(int num_threads) {
  if (num_threads <= 0) num_threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  for (int w = 1; w < num_threads; ++w) workers_.emplace_back([this, w] { WorkerLoop(w); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void ThreadPool::Drain(int worker) {
  while (true) {
    const int task = next_.fetch_add(1, std::memory_order_relaxed);
    if (task >= num_tasks_) break;
    (*fn_)(task, worker);
    remaining_.fetch_sub(1, std::memory_order_acq_rel);
  }
}

void ThreadPool::ParallelFor(int num_tasks, const std::function<void(int, int)>& fn) {
  if (num_tasks <= 0) return;
  if (workers_.empty() || num_tasks == 1) {
    for (int t = 0; t < num_tasks; ++t) fn(t, 0);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    fn_ = &fn;
    num_tasks_ = num_tasks;
    next_.store(0);
    remaining_.store(num_tasks);
    ++generation_;
  }
  wake_.notify_all();
  Drain(0);
  // Tasks taken by workers may still be running; wait for them, and for every worker to leave
  // Drain() so that fn_ can be reset safely.
  std::unique_lock<std::mutex> lock(mutex_);
  done_.wait(lock, [this] { return remaining_.load() == 0 && busy_ == 0; });
  fn_ = nullptr;
  num_tasks_ = 0;
}

void ThreadPool::WorkerLoop(int worker) {
  uint64_t seen = 0;
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
    if (stop_) return;
    seen = generation_;
    ++busy_;
    lock.unlock();
    Drain(worker);
    lock.lock();
    --busy_;
    if (busy_ == 0 && remaining_.load() == 0) done_.notify_all();
  }
}

}  // namespace ptm::label

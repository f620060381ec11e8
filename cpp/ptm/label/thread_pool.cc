#include "ptm/label/thread_pool.h"

#include <algorithm>
#include <chrono>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define PTM_CPU_RELAX() _mm_pause()
#elif defined(__aarch64__)
#define PTM_CPU_RELAX() asm volatile("yield")
#else
#define PTM_CPU_RELAX() ((void)0)
#endif

namespace ptm::label {

ThreadPool::ThreadPool(int num_threads, double spin_us) : spin_us_(std::max(0.0, spin_us)) {
  if (num_threads <= 0) num_threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  for (int w = 1; w < num_threads; ++w) workers_.emplace_back([this, w] { WorkerLoop(w); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
    stop_flag_.store(true);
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
  bool notify = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    fn_ = &fn;
    num_tasks_ = num_tasks;
    next_.store(0);
    remaining_.store(num_tasks);
    generation_.fetch_add(1, std::memory_order_release);
    notify = sleeping_.load() > 0;
  }
  if (notify) wake_.notify_all();
  Drain(0);
  // Tasks taken by workers may still be running: spin while they finish (they are short), then
  // make sure no worker is left inside Drain() before fn_ is reset. A worker joins a loop only
  // under mutex_, so once busy_ is 0 under the lock none can start on this one.
  for (int k = 1; remaining_.load(std::memory_order_acquire) != 0 || busy_.load(std::memory_order_acquire) != 0; ++k) {
    PTM_CPU_RELAX();
    if ((k & 63) == 0) std::this_thread::yield();  // a worker descheduled mid-task, or on this core
  }
  std::lock_guard<std::mutex> lock(mutex_);
  while (busy_.load(std::memory_order_acquire) != 0) PTM_CPU_RELAX();
  fn_ = nullptr;
  num_tasks_ = 0;
}

void ThreadPool::WorkerLoop(int worker) {
  using Clock = std::chrono::steady_clock;
  const auto spin = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::micro>(spin_us_));
  uint64_t seen = 0;
  while (true) {
    // Spin for a new loop first (cheap to start), then sleep.
    if (spin.count() > 0) {
      const auto until = Clock::now() + spin;
      int k = 0;
      while (generation_.load(std::memory_order_acquire) == seen && !stop_flag_.load(std::memory_order_relaxed)) {
        PTM_CPU_RELAX();
        if ((++k & 63) == 0) {
          if (Clock::now() >= until) break;
          // Should the scheduler have put this worker on the caller's core, give it the core.
          std::this_thread::yield();
        }
      }
    }
    std::unique_lock<std::mutex> lock(mutex_);
    if (generation_.load() == seen && !stop_) {
      sleeping_.fetch_add(1);
      wake_.wait(lock, [&] { return stop_ || generation_.load() != seen; });
      sleeping_.fetch_sub(1);
    }
    if (stop_) return;
    seen = generation_.load();
    if (fn_ == nullptr) continue;  // that loop has already ended (its caller took every task)
    busy_.fetch_add(1, std::memory_order_acq_rel);
    lock.unlock();
    Drain(worker);
    busy_.fetch_sub(1, std::memory_order_acq_rel);
  }
}

}  // namespace ptm::label

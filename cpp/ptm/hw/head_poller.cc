#include "ptm/hw/head_poller.h"

#include <pthread.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

namespace ptm::hw {

HeadPoller::HeadPoller(std::vector<HeadLink*> links, double rate_hz) {
  if (!(rate_hz > 0 && rate_hz <= 100000)) {
    throw std::invalid_argument("HeadPoller: rate_hz must be in (0, 100000], got " +
                                std::to_string(rate_hz));
  }
  for (size_t i = 0; i < links.size(); ++i) {
    if (links[i] == nullptr) throw std::invalid_argument("HeadPoller: link " + std::to_string(i) + " is null");
    workers_.push_back(std::make_unique<Worker>());
    workers_.back()->link = links[i];
  }
  period_ns_ = static_cast<int64_t>(std::llround(1e9 / rate_hz));
}

HeadPoller::~HeadPoller() { Stop(); }

void HeadPoller::Start() {
  if (running_) return;
  stop_ = false;
  running_ = true;
  for (auto& w : workers_) {
    w->thread = std::thread([this, p = w.get()] { Run(p); });
    // "hw <camera id>" in top -H / perf (at most 15 characters).
    pthread_setname_np(w->thread.native_handle(), ("hw " + w->link->camera_id()).substr(0, 15).c_str());
  }
}

void HeadPoller::Stop() {
  stop_ = true;
  for (auto& w : workers_) {
    {
      std::lock_guard<std::mutex> lock(w->mu);
      w->wake = true;
    }
    w->cv.notify_one();
  }
  for (auto& w : workers_) {
    if (w->thread.joinable()) w->thread.join();
  }
  running_ = false;
}

void HeadPoller::RequestLatch(int i, int64_t frame_index, int64_t exposure_ns, int64_t period_ns) {
  if (i < 0 || i >= num_links()) {
    throw std::invalid_argument("HeadPoller::RequestLatch: link " + std::to_string(i) +
                                " out of range [0, " + std::to_string(num_links()) + ")");
  }
  Worker& w = *workers_[i];
  if (!w.link->latch_active()) return;
  w.link->RequestLatch(frame_index, exposure_ns, period_ns);
  {
    std::lock_guard<std::mutex> lock(w.mu);
    w.wake = true;
  }
  w.cv.notify_one();
}

int64_t HeadPoller::num_cycles() const {
  if (workers_.empty()) return 0;
  int64_t n = INT64_MAX;
  for (const auto& w : workers_) n = std::min(n, w->cycles.load());
  return n;
}

int64_t HeadPoller::link_cycles(int i) const {
  if (i < 0 || i >= num_links()) {
    throw std::invalid_argument("HeadPoller::link_cycles: link " + std::to_string(i) +
                                " out of range [0, " + std::to_string(num_links()) + ")");
  }
  return workers_[i]->cycles.load();
}

int64_t HeadPoller::num_overruns() const {
  int64_t n = 0;
  for (const auto& w : workers_) n += w->overruns.load();
  return n;
}

int64_t HeadPoller::max_cycle_ns() const {
  int64_t n = 0;
  for (const auto& w : workers_) n = std::max(n, w->max_cycle_ns.load());
  return n;
}

void HeadPoller::Run(Worker* w) {
  int64_t next = SteadyNowNs();
  while (!stop_) {
    if (w->link->latch_requested()) w->link->ServiceLatch(SteadyNowNs());
    if (SteadyNowNs() < next) {
      // Until the next poll, or a latch request.
      std::unique_lock<std::mutex> lock(w->mu);
      w->cv.wait_until(lock, std::chrono::steady_clock::time_point(std::chrono::nanoseconds(next)),
                       [&] { return w->wake; });
      w->wake = false;
      continue;
    }
    const int64_t start = SteadyNowNs();
    w->link->Poll(start);
    const int64_t end = SteadyNowNs();
    ++w->cycles;
    const int64_t took = end - start;
    if (took > w->max_cycle_ns) w->max_cycle_ns = took;
    next += period_ns_;
    if (end > next) {
      ++w->overruns;
      next = end;  // re-anchor
    }
  }
}

}  // namespace ptm::hw

#include "ptm/hw/head_poller.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

namespace ptm::hw {

HeadPoller::HeadPoller(std::vector<HeadLink*> links, double rate_hz) : links_(std::move(links)) {
  if (!(rate_hz > 0 && rate_hz <= 100000)) {
    throw std::invalid_argument("HeadPoller: rate_hz must be in (0, 100000], got " +
                                std::to_string(rate_hz));
  }
  for (size_t i = 0; i < links_.size(); ++i) {
    if (links_[i] == nullptr) throw std::invalid_argument("HeadPoller: link " + std::to_string(i) + " is null");
  }
  period_ns_ = static_cast<int64_t>(std::llround(1e9 / rate_hz));
}

HeadPoller::~HeadPoller() { Stop(); }

void HeadPoller::Start() {
  if (running_) return;
  stop_ = false;
  running_ = true;
  thread_ = std::thread([this] { Run(); });
}

void HeadPoller::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  running_ = false;
}

void HeadPoller::Run() {
  int64_t next = SteadyNowNs();
  while (!stop_) {
    const int64_t start = SteadyNowNs();
    for (HeadLink* link : links_) link->Poll(SteadyNowNs());
    const int64_t end = SteadyNowNs();
    ++num_cycles_;
    const int64_t took = end - start;
    if (took > max_cycle_ns_) max_cycle_ns_ = took;
    next += period_ns_;
    if (end > next) {
      ++num_overruns_;
      next = end;  // re-anchor
      continue;
    }
    std::this_thread::sleep_for(std::chrono::nanoseconds(next - end));
  }
}

}  // namespace ptm::hw

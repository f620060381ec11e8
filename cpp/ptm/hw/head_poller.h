// Polls a set of HeadLinks from one thread at a fixed rate: the studio's hardware thread. The
// encoders are then sampled independently of the camera frames, and the pipeline takes each
// head's angle at a frame's exposure time from HeadLink::AnglesAt (interpolate.h). Commands are
// latched with HeadLink::Command from any thread and go out on the next cycle.
//
// A cycle polls every link once (a link in back-off costs nothing); a cycle that takes longer
// than the period is an overrun: the next starts at once and the schedule re-anchors (no burst
// of catch-up cycles).
#pragma once

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "ptm/hw/head_link.h"

namespace ptm::hw {

class HeadPoller {
 public:
  // `links` must outlive the poller.
  HeadPoller(std::vector<HeadLink*> links, double rate_hz);  // throws std::invalid_argument
  ~HeadPoller();
  HeadPoller(const HeadPoller&) = delete;
  HeadPoller& operator=(const HeadPoller&) = delete;

  void Start();
  // Stops after the current cycle (idempotent). The links stay connected: call
  // HeadLink::Shutdown to hold and disable.
  void Stop();
  bool running() const { return running_; }

  int64_t num_cycles() const { return num_cycles_; }
  int64_t num_overruns() const { return num_overruns_; }
  // Longest cycle so far, ns.
  int64_t max_cycle_ns() const { return max_cycle_ns_; }

 private:
  void Run();

  std::vector<HeadLink*> links_;
  int64_t period_ns_;
  std::thread thread_;
  std::atomic<bool> running_{false}, stop_{false};
  std::atomic<int64_t> num_cycles_{0}, num_overruns_{0}, max_cycle_ns_{0};
};

}  // namespace ptm::hw

// Polls a set of HeadLinks at a fixed rate: the studio's hardware threads. The encoders are then
// sampled independently of the camera frames, and the pipeline takes each head's angle at a
// frame's exposure time from HeadLink::AnglesAt (interpolate.h). Commands are latched with
// HeadLink::Command from any thread and go out on the next cycle of that link.
//
// One thread per link, each on its own schedule: a driver that stops answering blocks only its
// own link's thread (for the response timeout of each attempt), never another head's samples.
// The cost is one wake-up per link and period instead of one per period (measured in
// docs/hardware.md: a few percent of one core for six heads at 500 Hz). A cycle polls its link
// once (a link in back-off costs nothing); a cycle that takes longer than the period is an
// overrun: the next starts at once and that link's schedule re-anchors (no burst of catch-up
// cycles).
//
// A position latch request (RequestLatch) wakes the link's thread at once: it reads the latch
// before anything else (after the request in flight, if any), so a frame waits for one register
// read per axis, not for the next poll.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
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
  // Stops after each link's current cycle (idempotent); a link blocked on a silent driver ends
  // its request first (at most its response timeout per attempt). The links stay connected:
  // call HeadLink::Shutdown to hold and disable.
  void Stop();
  bool running() const { return running_; }

  int num_links() const { return static_cast<int>(workers_.size()); }
  // HeadLink::RequestLatch on link i, and wakes its thread to service it.
  void RequestLatch(int i, int64_t frame_index, int64_t exposure_ns, int64_t period_ns);
  // Cycles of the least polled link (every link was polled at least this often).
  int64_t num_cycles() const;
  // Cycles of link i (its Poll calls by the poller).
  int64_t link_cycles(int i) const;
  // Overruns, summed over the links.
  int64_t num_overruns() const;
  // Longest cycle of any link so far, ns.
  int64_t max_cycle_ns() const;

 private:
  struct Worker {
    HeadLink* link = nullptr;
    std::thread thread;
    std::atomic<int64_t> cycles{0}, overruns{0}, max_cycle_ns{0};
    std::mutex mu;
    std::condition_variable cv;
    bool wake = false;  // guarded by mu
  };
  void Run(Worker* w);

  std::vector<std::unique_ptr<Worker>> workers_;
  int64_t period_ns_;
  std::atomic<bool> running_{false}, stop_{false};
};

}  // namespace ptm::hw

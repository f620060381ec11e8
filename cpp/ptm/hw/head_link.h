// The link to one camera's pan-tilt head: a DriverClient plus the state machine the studio
// drives once per frame (or from a dedicated hardware thread).
//
//   kIdle --Poll--> connect, enable --ok--> kOk <--------------------------+
//                         |                  | a read / write fails        | a retry succeeds
//                         +--fails--+        v                             |
//                                   +--> kUnknown (pose unknown, logged once) --> retries with
//                                        exponential back-off (kReconnecting while the link
//                                        itself is down: timeouts, refused, reset) ---+
//   Shutdown(): hold (target = the last measured angle), disable both axes, close -> kShutdown
//
// While the state is not kOk, LatestSample() is empty: the camera's centroids must not be used
// (its pose is unknown). A fault is logged once when it starts and once when it ends, never per
// frame. Poll never throws and never blocks longer than the driver's response timeout times the
// number of requests of one poll; attempts during back-off return immediately.
//
// Threading: Poll and Shutdown do I/O and must be called from one thread; Command, State,
// LatestSample, History and the counters may be called from any thread.
#pragma once

#include <cmath>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "ptm/hw/driver_client.h"
#include "ptm/hw/interpolate.h"

namespace ptm::hw {

enum class HeadState { kIdle, kOk, kUnknown, kReconnecting, kShutdown };
const char* HeadStateName(HeadState state);

struct HeadLinkOptions {
  // First retry delay after a fault, ms.
  double backoff_initial_ms = 10.0;
  // Each further failed retry multiplies the delay by this.
  double backoff_factor = 2.0;
  // Longest retry delay, ms.
  double backoff_max_ms = 1000.0;
  // Encoder samples kept for interpolation (oldest dropped).
  int history_size = 4096;
  // Turn the servos on after (re)connecting.
  bool enable_on_connect = true;
  // Home both axes after the first connection.
  bool home_on_connect = false;
  // Stamp samples with the Poll argument now_ns instead of the steady clock (lock-step
  // simulation, where time is simulated).
  bool stamp_with_poll_time = false;
  // When the register map has the driver's clock, stamp samples with the latch time it gives,
  // mapped onto the steady clock (DriverClockSync), instead of the request midpoint.
  bool use_driver_clock = true;
  // Window of DriverClockSync, samples.
  int clock_sync_window = 256;
  // Joint angles outside these (rad) make the pose unknown (with the register map's own
  // plausible range, whichever is narrower).
  double min_pan_rad = -M_PI, max_pan_rad = M_PI;
  double min_tilt_rad = -M_PI, max_tilt_rad = M_PI;

  bool Check(std::string* why = nullptr) const;
};

// Log sink: one line per event (fault start, fault end, shutdown). Default: stderr.
using LogSink = std::function<void(const std::string&)>;

class HeadLink {
 public:
  HeadLink(std::string camera_id, DriverOptions driver, RegisterMap map, HeadLinkOptions options = {},
           LogSink log = nullptr);  // throws std::invalid_argument on bad options
  HeadLink(const HeadLink&) = delete;
  HeadLink& operator=(const HeadLink&) = delete;

  const std::string& camera_id() const { return camera_id_; }

  // One cycle: (re)connect if due, send the pending command, read both axes. Returns the state.
  HeadState Poll(int64_t now_ns);
  // Latches a target (rad); the next successful Poll sends it. Clamped to the joint range.
  void Command(double pan_rad, double tilt_rad);
  // The last sample, only while the pose is known (state kOk).
  std::optional<HeadSample> LatestSample() const;
  HeadState State() const;
  // The angles at t_ns from the sample history (see InterpolateHeadAngles).
  InterpolatedAngles AnglesAt(int64_t t_ns, const InterpolationOptions& options = {}) const;
  std::vector<HeadSample> History() const;
  // Holds position (target = last measured), disables both axes, closes the link.
  Status Shutdown();

  // The last error message (empty if none yet), and counters.
  std::string last_error() const;
  int64_t num_polls() const;
  int64_t num_faults() const;        // ok -> unknown transitions
  int64_t num_failed_attempts() const;
  int64_t num_log_lines() const;
  const DriverClient& client() const { return client_; }

 private:
  Status ConnectAndEnable();
  Status Cycle(int64_t now_ns, HeadSample* sample);
  void Fail(const Status& s, int64_t now_ns);
  void Log(const std::string& line);

  std::string camera_id_;
  HeadLinkOptions options_;
  LogSink log_;
  DriverClient client_;
  bool homed_once_ = false;
  double backoff_ms_ = 0.0;
  int64_t next_attempt_ns_ = 0;
  int64_t fault_start_ns_ = 0;
  int64_t attempts_in_fault_ = 0;

  void ResetClocks();
  int64_t clock_wrap_ns_ = 0;
  std::optional<DriverClockSync> pan_clock_, tilt_clock_;  // used by Poll's thread only

  mutable std::mutex mutex_;  // guards everything below
  HeadState state_ = HeadState::kIdle;
  bool has_command_ = false, command_sent_ = true;
  double command_pan_ = 0.0, command_tilt_ = 0.0;
  std::optional<HeadSample> latest_;
  std::deque<HeadSample> history_;
  std::string last_error_;
  int64_t num_polls_ = 0, num_faults_ = 0, num_failed_attempts_ = 0, num_log_lines_ = 0;
};

}  // namespace ptm::hw

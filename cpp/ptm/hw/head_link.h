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
// Drive state. Every successful poll also interprets the status word and alarm code it read
// (DriveState, Drive(), drive_detail()): alarm (status alarm bit or a non-zero alarm code),
// disabled (the enabled bit off on an axis the link had enabled: an operator's stop, a second
// Modbus client, a driver that dropped its enable), not following (servo on, but the axis stays
// beyond max_following_error_rad from the target the link wrote and has not moved that far
// towards it for not_following_ms: a jam, a load beyond the drive's torque; a slew closes on its
// target and so never trips it). The pose stays known while the encoders answer: a faulted
// head's camera is still usable, it must only not be aimed. A drive fault is logged once when it
// starts (and when it changes kind) and once when it ends.
// Re-enabling is deliberate: the link enables the servos when it (re)connects, so a driver that
// reset (which drops the connection) comes back enabled; but once it has seen a servo off or an
// alarm behind its back it never enables again by itself, not even after a reconnection (a real
// alarm or an operator's stop must not be cleared silently), until RequestEnable() or until the
// servos are read back on without an alarm (re-enabled by whoever stopped them). While the servo
// is off or in alarm, commands are latched but not written; they go out after re-enabling.
//
// Position latch (the map has latch_control / latch_status / latch_position and latch_count,
// and use_latch): after each (re)connection the link arms both axes' latch in continuous mode,
// so the drive captures the encoder on every edge of its input wired to the camera's trigger or
// strobe and counts the edges. RequestLatch(frame k, exposure t_k) asks for frame k's angles;
// ServiceLatch (the polling thread, at once) reads each axis' latch (one request per axis) and
// matches it to the frame by the edge counter: count = base_count + (k - base_frame). The base
// is taken from two readings that should each hold their frame's edge alone (read after t_k,
// answered within a period of it, the counter moved since the previous reading) and agree (one
// edge per frame between them). A count off the base is a miss for that frame, never another
// frame's angle: a few edges ahead (a late reading: the next frames' edges already captured)
// keeps the base unless it persists; behind (an edge lost) takes it anew. Requests that queued
// up while the link was busy are answered by one reading: the one frame whose count it holds is
// ok, the others missed (their value was overwritten). LatchFor(k): pending, ok (the angles at
// the exposure, to one encoder count), missed (use the polled samples) or failed (the read
// failed, the link is down, or kMaxPending requests queued up behind a blocked read: the pose
// is unknown).
//
// Threading: Poll, ServiceLatch and Shutdown do I/O and must be called from one thread;
// Command, RequestEnable, RequestLatch, LatchFor, State, Drive, LatestSample, History and the
// counters may be called from any thread.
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

// What the driver reports about its servo (see the header comment). Independent of HeadState:
// a head can be kOk (pose known) with its drive kDisabled.
enum class DriveState { kOk, kDisabled, kAlarm, kNotFollowing };
// "ok", "disabled", "alarm", "not-following".
const char* DriveStateName(DriveState state);

// One frame's reading of the position latch (header comment).
enum class LatchOutcome { kPending, kOk, kMissed, kFailed };
struct LatchResult {
  int64_t frame_index = -1;
  LatchOutcome outcome = LatchOutcome::kPending;
  double pan_rad = NAN, tilt_rad = NAN;  // kOk only
};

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
  // Arm and read the map's position latch when it has one with an edge counter (header comment).
  bool use_latch = true;
  // Joint angles outside these (rad) make the pose unknown (with the register map's own
  // plausible range, whichever is narrower).
  double min_pan_rad = -M_PI, max_pan_rad = M_PI;
  double min_tilt_rad = -M_PI, max_tilt_rad = M_PI;
  // An axis farther than this from the target the link wrote is off target, rad (0.05 = 2.9 deg:
  // well above a servo's lag behind the tracking controller's profile, well inside a lens's
  // half field of view).
  double max_following_error_rad = 0.05;
  // An axis off target that has not moved max_following_error_rad towards its target for this
  // long is not following, ms (a slew moves that far in a few ms; 500 ms is far beyond a start
  // from rest, and short against a take).
  double not_following_ms = 500.0;
  // A servo read as off after the link enabled it is not yet a fault until it was read on, or
  // for at most this long, ms (a real driver takes tens of ms to turn its servo on and release
  // its brake).
  double enable_settle_ms = 200.0;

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
  // The drive state from the last successful poll; kOk while no poll succeeded.
  DriveState Drive() const;
  // What is wrong, e.g. "tilt alarm 0x0031", "pan servo off"; empty when kOk.
  std::string drive_detail() const;
  // An operator's explicit re-enable: the next poll writes enable to both axes and lifts the
  // hold on re-enabling (a driver still in alarm refuses it and shows kAlarm again).
  void RequestEnable();
  // The position latch is in use (use_latch and the map has it with latch_count).
  bool latch_active() const { return latch_active_; }
  // Asks for frame `frame_index`'s latched angles, exposed at steady-clock `exposure_ns`, the
  // next frame's edge not before exposure_ns + period_ns (frames in increasing order; a frame
  // already asked for is ignored). No-op unless latch_active().
  static constexpr int kMaxPending = 8;
  void RequestLatch(int64_t frame_index, int64_t exposure_ns, int64_t period_ns);
  bool latch_requested() const;
  // Services the pending requests (the polling thread): reads both axes' latch and matches it.
  void ServiceLatch(int64_t now_ns);
  // Frame `frame_index`'s outcome (kPending while not serviced; kMissed once forgotten).
  LatchResult LatchFor(int64_t frame_index) const;
  // Called (on the thread that finished it, no lock held) whenever an outcome is in. Set before
  // the link is polled.
  void SetLatchCallback(std::function<void()> done) { latch_done_ = std::move(done); }
  int64_t num_latched() const;       // frames whose latch matched
  int64_t num_latch_missed() const;  // ... that did not (not stored, off the count, overwritten)
  int64_t num_latch_failed() const;  // ... whose read failed or never came
  // The angles at t_ns from the sample history (see InterpolateHeadAngles).
  InterpolatedAngles AnglesAt(int64_t t_ns, const InterpolationOptions& options = {}) const;
  std::vector<HeadSample> History() const;
  // Holds position (target = last measured), disables both axes, closes the link.
  Status Shutdown();

  // The last error message (empty if none yet), and counters.
  std::string last_error() const;
  int64_t num_polls() const;
  int64_t num_faults() const;        // ok -> unknown transitions
  int64_t num_drive_faults() const;  // transitions from DriveState::kOk to another drive state
  int64_t num_failed_attempts() const;
  int64_t num_log_lines() const;
  const DriverClient& client() const { return client_; }

 private:
  Status ConnectAndEnable(int64_t now_ns);
  Status EnableBoth(int64_t now_ns);
  Status Cycle(int64_t now_ns, HeadSample* sample);
  void Fail(const Status& s, int64_t now_ns);
  void Log(const std::string& line);
  // One axis' following check (Poll's thread): not following after not_following_ms off target
  // without moving max_following_error_rad towards it.
  struct FollowWatch {
    bool off_target = false;
    int direction = 0;         // sign of target - actual when the mark was set
    double mark_rad = 0.0;     // position at the last progress
    int64_t mark_ns = 0;       // time of the last progress (or of leaving the target)
  };
  bool Following(FollowWatch* w, double target_rad, double actual_rad, int64_t now_ns) const;
  void UpdateDrive(const AxisReading& pan, const AxisReading& tilt, int64_t now_ns);

  std::string camera_id_;
  HeadLinkOptions options_;
  LogSink log_;
  DriverClient client_;
  bool homed_once_ = false;
  double backoff_ms_ = 0.0;
  int64_t next_attempt_ns_ = 0;
  int64_t fault_start_ns_ = 0;
  int64_t attempts_in_fault_ = 0;

  // Drive state, Poll's thread only.
  bool enabled_by_link_ = false;  // the link enabled the servos (a servo off is then a fault)
  bool hold_enable_ = false;      // a stop was seen: never re-enable until RequestEnable
  bool has_target_ = false;       // a target was written since the servos were enabled
  int64_t enabled_at_ns_ = 0;     // when the link last wrote enable
  bool awaiting_servo_on_ = false;  // since then, the servos were not yet read on
  double target_pan_ = 0.0, target_tilt_ = 0.0;
  FollowWatch pan_watch_, tilt_watch_;
  int64_t drive_fault_start_ns_ = 0;

  void ResetClocks();
  void FinishLatch(LatchResult r);
  std::function<void()> latch_done_;
  // Latch matching, the polling thread only (header comment); per axis.
  bool latch_active_ = false;
  int64_t latch_count_span_ = 0;
  bool latch_based_[2] = {false, false};
  int64_t latch_base_count_[2] = {0, 0}, latch_base_frame_[2] = {0, 0};
  int64_t latch_last_count_[2] = {-1, -1};
  bool latch_candidate_[2] = {false, false};
  int latch_ahead_[2] = {0, 0};  // consecutive readings ahead of the base
  int64_t latch_candidate_count_[2] = {0, 0}, latch_candidate_frame_[2] = {0, 0};
  int64_t clock_wrap_ns_ = 0;
  std::optional<DriverClockSync> pan_clock_, tilt_clock_;  // used by Poll's thread only

  mutable std::mutex mutex_;  // guards everything below
  HeadState state_ = HeadState::kIdle;
  bool has_command_ = false, command_sent_ = true;
  double command_pan_ = 0.0, command_tilt_ = 0.0;
  std::optional<HeadSample> latest_;
  std::deque<HeadSample> history_;
  std::string last_error_;
  DriveState drive_ = DriveState::kOk;
  std::string drive_detail_;
  bool enable_requested_ = false;
  int64_t num_polls_ = 0, num_faults_ = 0, num_failed_attempts_ = 0, num_log_lines_ = 0;
  int64_t num_drive_faults_ = 0;
  // Latch requests and results (guarded by mutex_).
  struct LatchRequest {
    int64_t frame_index = -1, exposure_ns = 0, period_ns = 0;
  };
  std::deque<LatchRequest> latch_requests_;  // oldest first
  int64_t last_latch_request_ = INT64_MIN;
  std::deque<LatchResult> latch_results_;  // newest last, a few frames
  int64_t num_latched_ = 0, num_latch_missed_ = 0, num_latch_failed_ = 0;
};

}  // namespace ptm::hw

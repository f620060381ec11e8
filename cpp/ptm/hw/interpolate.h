// Head angles at a frame's exposure time from timestamped encoder samples.
//
// The encoders are read asynchronously to the cameras' genlock, so the pipeline needs the angle
// at each frame's mid-exposure time t. Between the two samples that bracket t it interpolates
// linearly,
//   q(t) = q_i + (q_{i+1} - q_i) (t - t_i) / (t_{i+1} - t_i),
// which for a head at constant velocity is exact and otherwise errs by at most
// |q''| dt^2 / 8 (dt the sample spacing: 4 ms at 262 Hz and 300 rad/s^2 give 0.6 mrad; poll
// faster for less). Outside the samples it extrapolates linearly from the nearest two, at most
// max_extrapolation_ns; a bracketing pair farther apart than max_gap_ns (a fault, a stall) is
// flagged. The caller decides: kOk and kExtrapolated are usable, kGap / kOutOfRange / kEmpty
// mean the pose at t is unknown.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <vector>

namespace ptm::hw {

// One encoder sample of a head (both axes read in one Poll).
struct HeadSample {
  // Host steady clock, ns: the driver's latch time mapped through DriverClockSync when the map
  // has the driver's clock, else the request midpoint (or simulated time in lock-step runs).
  int64_t timestamp_ns = 0;
  bool has_driver_timestamp = false;
  int64_t driver_timestamp_ns = 0;  // pan driver's clock, if the map has one
  double pan_rad = 0.0, tilt_rad = 0.0;
  double pan_velocity_rad_s = 0.0, tilt_velocity_rad_s = 0.0;  // NaN if not reported
  int pan_status = 0, tilt_status = 0;  // status words (-1 = none)
  int pan_alarm = 0, tilt_alarm = 0;
};

enum class InterpolationFlag {
  kOk,            // t lies between two samples closer than max_gap_ns
  kExtrapolated,  // t is outside the samples but within max_extrapolation_ns of the nearest
  kGap,           // t lies between two samples farther apart than max_gap_ns
  kOutOfRange,    // beyond max_extrapolation_ns of the samples (or a lone sample not at t)
  kEmpty,         // no samples
};
const char* InterpolationFlagName(InterpolationFlag flag);

struct InterpolationOptions {
  // Largest spacing of two bracketing samples that still interpolates, ns.
  int64_t max_gap_ns = 20'000'000;
  // Farthest extrapolation beyond the first / last sample, ns.
  int64_t max_extrapolation_ns = 10'000'000;
};

struct InterpolatedAngles {
  InterpolationFlag flag = InterpolationFlag::kEmpty;
  double pan_rad = 0.0, tilt_rad = 0.0;  // NaN unless kOk / kExtrapolated
  bool usable() const {
    return flag == InterpolationFlag::kOk || flag == InterpolationFlag::kExtrapolated;
  }
};

// `samples` sorted by timestamp_ns (non-decreasing); duplicates of a time are allowed.
InterpolatedAngles InterpolateHeadAngles(const std::deque<HeadSample>& samples, int64_t t_ns,
                                         const InterpolationOptions& options = {});
InterpolatedAngles InterpolateHeadAngles(const std::vector<HeadSample>& samples, int64_t t_ns,
                                         const InterpolationOptions& options = {});

}  // namespace ptm::hw

namespace ptm::hw {

// Maps a driver's own clock (latched with the encoder) onto the host's steady clock, so samples
// can be stamped with the time the driver latched them instead of the host's request midpoint
// (which jitters with the request's round trip).
//
// Each sample gives host_start <= driver_time + offset <= host_end (the latch happened during
// the request). The estimate is the midpoint-based offset of the sample with the shortest round
// trip in a sliding window (the tightest bracket; NTP's minimum-delay filter); it is re-chosen as
// the window slides, so drift between the clocks is followed at the window's time scale. The
// driver clock wraps at `wrap_ns` (e.g. 2^32 us for a 32-bit microsecond counter) and is
// unwrapped against the previous reading (readings must come less than half a wrap apart).
class DriverClockSync {
 public:
  DriverClockSync(int64_t wrap_ns, int window = 256);  // throws std::invalid_argument

  // One reading: the request's host midpoint and round trip, and the raw driver time.
  void Add(int64_t host_midpoint_ns, int64_t round_trip_ns, int64_t driver_raw_ns);
  bool ready() const { return !window_.empty(); }
  // Host time of a raw driver time near the last reading (requires ready()).
  int64_t ToHost(int64_t driver_raw_ns) const;
  // Half the round trip of the sample the offset comes from: the bound on its error, ns.
  int64_t uncertainty_ns() const;
  int64_t offset_ns() const;

 private:
  int64_t Unwrap(int64_t raw) const;
  struct Entry {
    int64_t offset_ns, round_trip_ns;
  };
  int64_t wrap_ns_;
  size_t window_size_;
  std::deque<Entry> window_;
  int64_t last_unwrapped_ = 0;
  bool has_last_ = false;
};

}  // namespace ptm::hw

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

#include <cstdint>
#include <deque>
#include <vector>

namespace ptm::hw {

// One encoder sample of a head (both axes read in one Poll).
struct HeadSample {
  int64_t timestamp_ns = 0;         // host steady clock (or simulated time), mid-read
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

// Head angles at the exposure time from timestamped encoder samples.
//
// The heads move while the shutter is open (tracking a subject at up to ~2 rad/s), so the angles
// used for frame k are those at the exposure midpoint t_k, linearly interpolated between the two
// encoder samples that bracket it:
//   q(t_k) = q_i + (q_{i+1} - q_i) (t_k - t_i) / (t_{i+1} - t_i),   t_i <= t_k <= t_{i+1}.
// A sample gap wider than `max_gap_ns` or a time outside the samples by more than
// `max_extrapolation_ns` makes the pose unknown for that frame (status, never a guess).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace ptm {

struct EncoderSample {
  int64_t timestamp_ns = 0;
  double pan_rad = 0.0;
  double tilt_rad = 0.0;
};

enum class AngleStatus {
  kOk = 0,
  kNoSamples,        // the track is empty
  kBeforeSamples,    // t earlier than the first sample by more than max_extrapolation_ns
  kAfterSamples,     // t later than the last sample by more than max_extrapolation_ns
  kGap,              // the bracketing samples are more than max_gap_ns apart
  kNotFinite,        // a bracketing sample holds NaN / inf
};
const char* AngleStatusName(AngleStatus s);

struct HeadAngles {
  AngleStatus status = AngleStatus::kNoSamples;
  double pan_rad = 0.0;
  double tilt_rad = 0.0;
  bool ok() const { return status == AngleStatus::kOk; }
};

class EncoderTrack {
 public:
  EncoderTrack() = default;
  // Samples must be in strictly increasing timestamp order; throws std::invalid_argument naming
  // the first offending index otherwise.
  explicit EncoderTrack(std::vector<EncoderSample> samples);

  const std::vector<EncoderSample>& samples() const { return samples_; }
  bool empty() const { return samples_.empty(); }

  // Angles at time t (ns). Within max_extrapolation_ns outside the samples the nearest end
  // sample is held (the heads cannot move far in that time); beyond it the status says why.
  HeadAngles At(int64_t t_ns, int64_t max_gap_ns = 20'000'000,
                int64_t max_extrapolation_ns = 2'000'000) const;

 private:
  std::vector<EncoderSample> samples_;
};

}  // namespace ptm

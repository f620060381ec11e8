#include "ptm/reconstruct/encoder.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ptm {

const char* AngleStatusName(AngleStatus s) {
  switch (s) {
    case AngleStatus::kOk: return "ok";
    case AngleStatus::kNoSamples: return "no encoder samples";
    case AngleStatus::kBeforeSamples: return "exposure before the first encoder sample";
    case AngleStatus::kAfterSamples: return "exposure after the last encoder sample";
    case AngleStatus::kGap: return "gap in the encoder samples around the exposure";
    case AngleStatus::kNotFinite: return "encoder sample is not finite";
  }
  return "?";
}

EncoderTrack::EncoderTrack(std::vector<EncoderSample> samples) : samples_(std::move(samples)) {
  for (size_t i = 1; i < samples_.size(); ++i) {
    if (samples_[i].timestamp_ns <= samples_[i - 1].timestamp_ns) {
      throw std::invalid_argument("EncoderTrack: sample " + std::to_string(i) + " (t = " +
                                  std::to_string(samples_[i].timestamp_ns) +
                                  " ns) is not after sample " + std::to_string(i - 1) + " (t = " +
                                  std::to_string(samples_[i - 1].timestamp_ns) + " ns)");
    }
  }
}

HeadAngles EncoderTrack::At(int64_t t, int64_t max_gap_ns, int64_t max_extrapolation_ns) const {
  HeadAngles out;
  if (samples_.empty()) return out;
  auto finite = [](const EncoderSample& s) {
    return std::isfinite(s.pan_rad) && std::isfinite(s.tilt_rad);
  };
  auto hold = [&](const EncoderSample& s) {
    out.status = finite(s) ? AngleStatus::kOk : AngleStatus::kNotFinite;
    out.pan_rad = s.pan_rad;
    out.tilt_rad = s.tilt_rad;
    return out;
  };
  if (t <= samples_.front().timestamp_ns) {
    if (samples_.front().timestamp_ns - t > max_extrapolation_ns) {
      out.status = AngleStatus::kBeforeSamples;
      return out;
    }
    return hold(samples_.front());
  }
  if (t >= samples_.back().timestamp_ns) {
    if (t - samples_.back().timestamp_ns > max_extrapolation_ns) {
      out.status = AngleStatus::kAfterSamples;
      return out;
    }
    return hold(samples_.back());
  }
  const auto it = std::upper_bound(samples_.begin(), samples_.end(), t,
                                   [](int64_t v, const EncoderSample& s) { return v < s.timestamp_ns; });
  const EncoderSample& b = *it;
  const EncoderSample& a = *(it - 1);
  if (b.timestamp_ns - a.timestamp_ns > max_gap_ns) {
    out.status = AngleStatus::kGap;
    return out;
  }
  if (!finite(a) || !finite(b)) {
    out.status = AngleStatus::kNotFinite;
    return out;
  }
  const double s = static_cast<double>(t - a.timestamp_ns) /
                   static_cast<double>(b.timestamp_ns - a.timestamp_ns);
  out.status = AngleStatus::kOk;
  out.pan_rad = a.pan_rad + s * (b.pan_rad - a.pan_rad);
  out.tilt_rad = a.tilt_rad + s * (b.tilt_rad - a.tilt_rad);
  return out;
}

}  // namespace ptm

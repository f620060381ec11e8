#include "ptm/hw/interpolate.h"

#include <algorithm>
#include <cmath>

namespace ptm::hw {

const char* InterpolationFlagName(InterpolationFlag flag) {
  switch (flag) {
    case InterpolationFlag::kOk: return "ok";
    case InterpolationFlag::kExtrapolated: return "extrapolated";
    case InterpolationFlag::kGap: return "gap";
    case InterpolationFlag::kOutOfRange: return "out_of_range";
    case InterpolationFlag::kEmpty: return "empty";
  }
  return "?";
}

namespace {

template <typename Container>
InterpolatedAngles Interpolate(const Container& s, int64_t t, const InterpolationOptions& o) {
  InterpolatedAngles out;
  out.pan_rad = out.tilt_rad = NAN;
  if (s.empty()) return out;
  auto line = [&](const HeadSample& a, const HeadSample& b) {
    const double span = static_cast<double>(b.timestamp_ns - a.timestamp_ns);
    const double w = span > 0 ? static_cast<double>(t - a.timestamp_ns) / span : 0.0;
    out.pan_rad = a.pan_rad + (b.pan_rad - a.pan_rad) * w;
    out.tilt_rad = a.tilt_rad + (b.tilt_rad - a.tilt_rad) * w;
  };
  // First sample with timestamp > t.
  const auto upper = std::upper_bound(
      s.begin(), s.end(), t, [](int64_t v, const HeadSample& x) { return v < x.timestamp_ns; });
  if (upper != s.begin() && std::prev(upper)->timestamp_ns == t) {  // exact hit
    const HeadSample& h = *std::prev(upper);
    out.flag = InterpolationFlag::kOk;
    out.pan_rad = h.pan_rad;
    out.tilt_rad = h.tilt_rad;
    return out;
  }
  if (s.size() < 2) {
    out.flag = InterpolationFlag::kOutOfRange;  // one sample gives no slope
    return out;
  }
  if (upper == s.begin() || upper == s.end()) {
    const bool before = upper == s.begin();
    const HeadSample& a = before ? s[0] : s[s.size() - 2];
    const HeadSample& b = before ? s[1] : s[s.size() - 1];
    const int64_t distance = before ? a.timestamp_ns - t : t - b.timestamp_ns;
    if (distance > o.max_extrapolation_ns || b.timestamp_ns - a.timestamp_ns > o.max_gap_ns) {
      out.flag = InterpolationFlag::kOutOfRange;
      return out;
    }
    out.flag = InterpolationFlag::kExtrapolated;
    line(a, b);
    return out;
  }
  const HeadSample& a = *std::prev(upper);
  const HeadSample& b = *upper;
  if (b.timestamp_ns - a.timestamp_ns > o.max_gap_ns) {
    out.flag = InterpolationFlag::kGap;
    return out;
  }
  out.flag = InterpolationFlag::kOk;
  line(a, b);
  return out;
}

}  // namespace

InterpolatedAngles InterpolateHeadAngles(const std::deque<HeadSample>& samples, int64_t t_ns,
                                         const InterpolationOptions& options) {
  return Interpolate(samples, t_ns, options);
}

InterpolatedAngles InterpolateHeadAngles(const std::vector<HeadSample>& samples, int64_t t_ns,
                                         const InterpolationOptions& options) {
  return Interpolate(samples, t_ns, options);
}

}  // namespace ptm::hw

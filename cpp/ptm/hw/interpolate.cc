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

#include <stdexcept>
#include <string>

namespace ptm::hw {

DriverClockSync::DriverClockSync(int64_t wrap_ns, int window) : wrap_ns_(wrap_ns) {
  if (wrap_ns <= 0) throw std::invalid_argument("DriverClockSync: wrap_ns must be > 0, got " + std::to_string(wrap_ns));
  if (window < 1) throw std::invalid_argument("DriverClockSync: window must be >= 1, got " + std::to_string(window));
  window_size_ = static_cast<size_t>(window);
}

int64_t DriverClockSync::Unwrap(int64_t raw) const {
  if (!has_last_) return raw;
  const int64_t base = last_unwrapped_ - ((last_unwrapped_ % wrap_ns_) + wrap_ns_) % wrap_ns_;
  int64_t t = base + ((raw % wrap_ns_) + wrap_ns_) % wrap_ns_;
  if (t - last_unwrapped_ > wrap_ns_ / 2) t -= wrap_ns_;
  if (last_unwrapped_ - t > wrap_ns_ / 2) t += wrap_ns_;
  return t;
}

void DriverClockSync::Add(int64_t host_midpoint_ns, int64_t round_trip_ns, int64_t driver_raw_ns) {
  const int64_t d = Unwrap(driver_raw_ns);
  last_unwrapped_ = d;
  has_last_ = true;
  window_.push_back({host_midpoint_ns - d, std::max<int64_t>(0, round_trip_ns)});
  while (window_.size() > window_size_) window_.pop_front();
}

namespace {
template <typename W>
auto Best(const W& w) {
  return std::min_element(w.begin(), w.end(), [](const auto& a, const auto& b) {
    return a.round_trip_ns < b.round_trip_ns;
  });
}
}  // namespace

int64_t DriverClockSync::offset_ns() const { return window_.empty() ? 0 : Best(window_)->offset_ns; }

int64_t DriverClockSync::uncertainty_ns() const {
  return window_.empty() ? 0 : Best(window_)->round_trip_ns / 2;
}

int64_t DriverClockSync::ToHost(int64_t driver_raw_ns) const {
  return Unwrap(driver_raw_ns) + offset_ns();
}

}  // namespace ptm::hw

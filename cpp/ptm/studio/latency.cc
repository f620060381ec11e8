#include "ptm/studio/latency.h"

#include <algorithm>
#include <chrono>
#include <cstdio>

namespace ptm::studio {

namespace {
int64_t Percentile(std::vector<int64_t> v, double q) {
  if (v.empty()) return 0;
  q = std::clamp(q, 0.0, 1.0);
  const size_t k = static_cast<size_t>(q * (v.size() - 1) + 0.5);
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}
}  // namespace

void LatencyStats::Add(int64_t ns) {
  if (ring_.size() < capacity_) {
    ring_.push_back(ns);
  } else {
    ring_[next_] = ns;
    next_ = (next_ + 1) % capacity_;
  }
  ++count_;
  max_ns_ = std::max(max_ns_, ns);
  if (window_.size() < capacity_) window_.push_back(ns);
}

int64_t LatencyStats::PercentileNs(double q) const { return Percentile(ring_, q); }
int64_t LatencyStats::WindowPercentileNs(double q) const { return Percentile(window_, q); }
void LatencyStats::ResetWindow() { window_.clear(); }

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::string FormatUs(int64_t ns) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f us", ns / 1000.0);
  return buf;
}

}  // namespace ptm::studio

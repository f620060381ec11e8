// Latency accounting like the vendors': per-stage and end-to-end durations of every frame,
// summarised as percentiles. Memory is bounded: the most recent `capacity` samples are kept
// (a ring); counts and the maximum cover the whole run. Thread-compatible (one writer).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace ptm::studio {

class LatencyStats {
 public:
  explicit LatencyStats(size_t capacity = 1 << 18) : capacity_(capacity) {}

  void Add(int64_t duration_ns);
  int64_t count() const { return count_; }
  int64_t max_ns() const { return max_ns_; }
  // q in [0, 1] over the retained samples (nearest rank); 0 when empty.
  int64_t PercentileNs(double q) const;
  // Percentile over the samples added since the last call of TakeWindow (for the status line).
  int64_t WindowPercentileNs(double q) const;
  void ResetWindow();

 private:
  size_t capacity_;
  std::vector<int64_t> ring_;
  size_t next_ = 0;
  int64_t count_ = 0;
  int64_t max_ns_ = 0;
  std::vector<int64_t> window_;
};

// Steady-clock now in ns (the clock every studio timestamp uses).
int64_t NowNs();

// "123.4 us" style formatting of a duration.
std::string FormatUs(int64_t ns);

}  // namespace ptm::studio

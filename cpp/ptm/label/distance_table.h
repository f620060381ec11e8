// Distance table of all point pairs (Kurihara et al. 2002, section 3.1, step 1), kept sorted by
// distance into buckets so that "every pair at distance d +- tol" is a range query instead of the
// paper's linear scan. Also keeps the dense n x n matrix for O(1) pair lookups.
//
// Build() is O(n^2): one stable counting sort into n^2/4 buckets of equal width over
// [0, max distance] (about two pairs per bucket; pairs keep their (i, j) order inside a bucket,
// so everything is deterministic). Sorting inside the buckets is not worth its cost: Range()
// returns the pairs of the buckets that overlap [lo, hi], and callers check each pair's d.
// Distances are float, in the input unit (mm).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace ptm::label {

class DistanceTable {
 public:
  struct Pair {
    float d;
    uint16_t i;  // i < j
    uint16_t j;
  };

  // xyz: n points, 3 consecutive doubles each. n must be <= 65535.
  void Build(const double* xyz, int n);

  int num_points() const { return n_; }
  int num_pairs() const { return static_cast<int>(pairs_.size()); }
  float Distance(int i, int j) const { return matrix_[static_cast<size_t>(i) * n_ + j]; }
  const float* Row(int i) const { return matrix_.data() + static_cast<size_t>(i) * n_; }
  const Pair& pair(int k) const { return pairs_[k]; }
  const std::vector<Pair>& pairs() const { return pairs_; }
  // The same pairs unsorted, in generation order (i, j) with i < j: the paper's plain table.
  const std::vector<Pair>& unsorted_pairs() const { return scratch_; }

  // Index range [first, last) of the bucketed pairs holding every pair with lo <= d <= hi; the
  // pairs of the two end buckets may lie outside [lo, hi] (check pair(k).d).
  std::pair<int, int> Range(float lo, float hi) const;
  // Bucket of distance d (pairs are ordered by bucket).
  int Bucket(float d) const { return static_cast<int>(std::min(d * scale_, static_cast<float>(num_buckets_ - 1))); }

 private:
  int n_ = 0;
  std::vector<float> matrix_;
  std::vector<Pair> pairs_;
  std::vector<Pair> scratch_;
  std::vector<uint32_t> bucket_end_;  // bucket_end_[b + 1]: end of bucket b
  int num_buckets_ = 1;
  float scale_ = 0.0f;
  std::vector<float> soa_;
};

}  // namespace ptm::label

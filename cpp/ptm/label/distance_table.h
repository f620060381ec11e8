// Distance table of all point pairs (Kurihara et al. 2002, section 3.1, step 1), kept sorted by
// distance so that "every pair at distance d +- tol" is a range query (binary search) instead of
// the paper's linear scan. Also keeps the dense n x n matrix for O(1) pair lookups.
//
// Build() is O(n^2): distances are bucketed by a counting sort over n^2/2 buckets spanning
// [0, max distance] and each bucket is finished by insertion sort, so the order is exact
// (ties broken by pair index, hence deterministic). Distances are float, in the input unit (mm).
#pragma once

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

  // Index range [first, last) of the sorted pairs with lo <= d <= hi.
  std::pair<int, int> Range(float lo, float hi) const;

 private:
  int n_ = 0;
  std::vector<float> matrix_;
  std::vector<Pair> pairs_;
  std::vector<Pair> scratch_;
  std::vector<uint32_t> bucket_start_;
  std::vector<float> sorted_d_;
  std::vector<float> soa_;
};

}  // namespace ptm::label

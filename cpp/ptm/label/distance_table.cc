#include "ptm/label/distance_table.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ptm::label {

void DistanceTable::Build(const double* xyz, int n) {
  if (n < 0 || n > 65535) throw std::invalid_argument("DistanceTable: n = " + std::to_string(n) + " out of range");
  n_ = n;
  matrix_.resize(static_cast<size_t>(n) * n);
  const int num_pairs = n * (n - 1) / 2;
  scratch_.resize(num_pairs);
  // Full rows in float, structure of arrays so that the inner loop vectorises.
  soa_.resize(3 * static_cast<size_t>(n));
  float* x = soa_.data();
  float* y = x + n;
  float* z = y + n;
  for (int i = 0; i < n; ++i) {
    x[i] = static_cast<float>(xyz[3 * i]);
    y[i] = static_cast<float>(xyz[3 * i + 1]);
    z[i] = static_cast<float>(xyz[3 * i + 2]);
  }
  float max_d = 0.0f;
  int k = 0;
  for (int i = 0; i < n; ++i) {
    float* __restrict row = matrix_.data() + static_cast<size_t>(i) * n;
    const float* __restrict xs = x;
    const float* __restrict ys = y;
    const float* __restrict zs = z;
    const float xi = xs[i], yi = ys[i], zi = zs[i];
    for (int j = 0; j < n; ++j) {
      const float dx = xs[j] - xi, dy = ys[j] - yi, dz = zs[j] - zi;
      row[j] = __builtin_sqrtf(dx * dx + dy * dy + dz * dz);
    }
    Pair* __restrict out = scratch_.data() + k;
    for (int j = i + 1; j < n; ++j) {
      out[j - i - 1] = Pair{row[j], static_cast<uint16_t>(i), static_cast<uint16_t>(j)};
      max_d = std::max(max_d, row[j]);
    }
    k += n - i - 1;
  }
  pairs_.resize(num_pairs);
  sorted_d_.resize(num_pairs);
  if (num_pairs == 0) return;
  // Counting sort into buckets, then insertion sort inside each bucket (about 2 pairs each).
  const int num_buckets = std::max(1, num_pairs / 2);
  const float scale = max_d > 0 ? (num_buckets - 1) / max_d : 0.0f;
  bucket_start_.assign(num_buckets + 1, 0);
  for (const Pair& p : scratch_) ++bucket_start_[static_cast<int>(p.d * scale) + 1];
  for (int b = 0; b < num_buckets; ++b) bucket_start_[b + 1] += bucket_start_[b];
  for (const Pair& p : scratch_) pairs_[bucket_start_[static_cast<int>(p.d * scale)]++] = p;
  // bucket_start_[b] now holds the end of bucket b; sort each bucket.
  uint32_t begin = 0;
  for (int b = 0; b < num_buckets; ++b) {
    const uint32_t end = bucket_start_[b];
    for (uint32_t x = begin + 1; x < end; ++x) {
      const Pair v = pairs_[x];
      uint32_t y = x;
      // Pairs were generated in (i, j) order, so a stable insertion sort keeps ties by pair index.
      while (y > begin && pairs_[y - 1].d > v.d) {
        pairs_[y] = pairs_[y - 1];
        --y;
      }
      pairs_[y] = v;
    }
    begin = end;
  }
  for (int x = 0; x < num_pairs; ++x) sorted_d_[x] = pairs_[x].d;
}

std::pair<int, int> DistanceTable::Range(float lo, float hi) const {
  const auto first = std::lower_bound(sorted_d_.begin(), sorted_d_.end(), lo);
  const auto last = std::upper_bound(first, sorted_d_.end(), hi);
  return {static_cast<int>(first - sorted_d_.begin()), static_cast<int>(last - sorted_d_.begin())};
}

}  // namespace ptm::label

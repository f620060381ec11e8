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
  num_buckets_ = std::max(1, num_pairs / 2);
  scale_ = max_d > 0 ? (num_buckets_ - 1) / max_d : 0.0f;
  bucket_end_.assign(num_buckets_ + 1, 0);
  if (num_pairs == 0) return;
  // One counting sort into n^2/4 buckets of equal width over [0, max distance] (about two pairs
  // each), stable, so pairs keep the (i, j) generation order inside a bucket.
  uint32_t* count = bucket_end_.data() + 1;
  for (const Pair& p : scratch_) ++count[static_cast<int>(p.d * scale_)];
  for (int b = 0; b < num_buckets_; ++b) bucket_end_[b + 1] += bucket_end_[b];
  // bucket_end_[b] is now the start of bucket b; advance it to its end while scattering.
  for (const Pair& p : scratch_) pairs_[bucket_end_[static_cast<int>(p.d * scale_)]++] = p;
  // Shift so that bucket_end_[b + 1] is the end of bucket b and bucket_end_[0] = 0.
  for (int b = num_buckets_; b > 0; --b) bucket_end_[b] = bucket_end_[b - 1];
  bucket_end_[0] = 0;
}

std::pair<int, int> DistanceTable::Range(float lo, float hi) const {
  if (pairs_.empty() || hi < lo || hi < 0.0f) return {0, 0};
  const float top = static_cast<float>(num_buckets_ - 1);
  const int b0 = static_cast<int>(std::clamp(lo * scale_, 0.0f, top));
  const int b1 = static_cast<int>(std::clamp(hi * scale_, 0.0f, top));
  return {static_cast<int>(bucket_end_[b0]), static_cast<int>(bucket_end_[b1 + 1])};
}

}  // namespace ptm::label

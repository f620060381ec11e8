#include "ptm/sim/random.h"

#include <algorithm>
#include <cmath>

namespace ptm::sim {

double InverseNormalCdf(double p) {
  // Phi(x) = 0.5 erfc(-x / sqrt(2)); bracket [-40, 40] then Newton with the exact density.
  if (p <= 0.0) return -INFINITY;
  if (p >= 1.0) return INFINITY;
  double lo = -40.0, hi = 40.0;
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
  }
  double x = 0.5 * (lo + hi);
  for (int i = 0; i < 3; ++i) {
    const double f = 0.5 * std::erfc(-x / std::sqrt(2.0)) - p;
    const double pdf = std::exp(-0.5 * x * x) / std::sqrt(2.0 * M_PI);
    if (pdf < 1e-300) break;
    x -= f / pdf;
  }
  return x;
}

double Xorshift64Star::Gaussian() {
  double u = Uniform();
  if (u <= 0.0) u = 0.5 / 9007199254740992.0;
  return InverseNormalCdf(u);
}

DarkNoiseTable::DarkNoiseTable(double mean_dn, double sigma_dn) {
  for (int i = 0; i < kSize; ++i) {
    const double g = InverseNormalCdf((i + 0.5) / kSize);
    const double v = std::nearbyint(mean_dn + sigma_dn * g);
    table_[i] = static_cast<uint8_t>(std::clamp(v, 0.0, 255.0));
  }
}

void DarkNoiseTable::Fill(uint64_t seed, uint8_t* out, int64_t n) const {
  Xorshift64Star rng(seed);
  const uint8_t* t = table_.data();
  constexpr uint64_t kMask = kSize - 1;
  int64_t i = 0;
  for (; i + 5 <= n; i += 5) {
    const uint64_t r = rng.Next();
    out[i + 0] = t[(r >> 4) & kMask];
    out[i + 1] = t[(r >> 16) & kMask];
    out[i + 2] = t[(r >> 28) & kMask];
    out[i + 3] = t[(r >> 40) & kMask];
    out[i + 4] = t[(r >> 52) & kMask];
  }
  if (i < n) {
    uint64_t r = rng.Next() >> 4;
    for (; i < n; ++i, r >>= kBits) out[i] = t[r & kMask];
  }
}

}  // namespace ptm::sim

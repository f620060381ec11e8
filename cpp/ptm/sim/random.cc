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
  // Four interleaved generators: a xorshift64* step is a serial chain of ~9 cycles, so one
  // stream would bound the fill at ~2 cycles per pixel; four hide that latency.
  Xorshift64Star g0(StreamSeed(seed, 0)), g1(StreamSeed(seed, 1)), g2(StreamSeed(seed, 2)),
      g3(StreamSeed(seed, 3));
  const uint8_t* t = table_.data();
  constexpr uint64_t kMask = kSize - 1;
  auto put5 = [t](uint8_t* o, uint64_t r) {
    o[0] = t[(r >> 4) & kMask];
    o[1] = t[(r >> 16) & kMask];
    o[2] = t[(r >> 28) & kMask];
    o[3] = t[(r >> 40) & kMask];
    o[4] = t[(r >> 52) & kMask];
  };
  int64_t i = 0;
  for (; i + 20 <= n; i += 20) {
    const uint64_t r0 = g0.Next(), r1 = g1.Next(), r2 = g2.Next(), r3 = g3.Next();
    put5(out + i, r0);
    put5(out + i + 5, r1);
    put5(out + i + 10, r2);
    put5(out + i + 15, r3);
  }
  for (; i + 5 <= n; i += 5) put5(out + i, g0.Next());
  if (i < n) {
    uint64_t r = g0.Next() >> 4;
    for (; i < n; ++i, r >>= kBits) out[i] = t[r & kMask];
  }
}

}  // namespace ptm::sim

// Fast, seeded, platform-independent randomness for the simulator.
//
// Every random stream is a xorshift64* generator (Marsaglia 2003; Vigna 2016, "An experimental
// exploration of Marsaglia's xorshift generators, scrambled") seeded through SplitMix64, so that a
// stream is a pure function of (seed, camera, frame): frames can be rendered in any order, by any
// number of threads, and two runs with one seed are byte-identical on every platform (integer
// arithmetic only; the Gaussian tables are built once from std::erfc, which is correctly rounded
// enough that the 8-bit table below cannot differ between libms).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace ptm::sim {

// SplitMix64 finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mixer used to derive seeds.
inline uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// Seed of the stream (seed, a, b), e.g. (studio seed, camera, frame).
inline uint64_t StreamSeed(uint64_t seed, uint64_t a, uint64_t b = 0) {
  return SplitMix64(SplitMix64(SplitMix64(seed) ^ a) ^ (b * 0xD1B54A32D192ED03ull));
}

// xorshift64*: 64-bit state (never zero), period 2^64 - 1, passes BigCrush in its high bits.
class Xorshift64Star {
 public:
  explicit Xorshift64Star(uint64_t seed) : state_(SplitMix64(seed) | 1ull) {}
  uint64_t Next() {
    state_ ^= state_ >> 12;
    state_ ^= state_ << 25;
    state_ ^= state_ >> 27;
    return state_ * 0x2545F4914F6CDD1Dull;
  }
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(Next() >> 11) * (1.0 / 9007199254740992.0); }
  // Standard normal by the inverse CDF of a uniform (slow path; tables below are the fast path).
  double Gaussian();

 private:
  uint64_t state_;
};

// Inverse of the standard normal CDF, Phi^-1(p) for p in (0, 1), by bisection + Newton on
// std::erfc; accurate to ~1e-14. Used to build tables, not per pixel.
double InverseNormalCdf(double p);

// Byte table of the rounded, clamped read-noise distribution of a dark pixel:
//   table[i] = clamp(round(mean_dn + sigma_dn * Phi^-1((i + 0.5) / kSize)), 0, 255)
// i.e. the quantiles of the 8-bit sensor output. Indexing it with 12 uniform random bits draws a
// dark pixel exactly from that distribution up to the 1/4096 quantile resolution (tails are cut
// at +-3.5 sigma). Because the sensor output is rounded to whole DN, its variance is
// sigma^2 + 1/12 DN^2 (Sheppard's correction) when sigma >~ 0.5 DN.
class DarkNoiseTable {
 public:
  static constexpr int kBits = 12;
  static constexpr int kSize = 1 << kBits;

  DarkNoiseTable(double mean_dn, double sigma_dn);
  const std::array<uint8_t, kSize>& table() const { return table_; }

  // Fills n bytes with independent dark-pixel samples from the stream `seed` (5 pixels per
  // 64-bit draw). Deterministic in (seed, n).
  void Fill(uint64_t seed, uint8_t* out, int64_t n) const;

 private:
  std::array<uint8_t, kSize> table_{};
};

}  // namespace ptm::sim

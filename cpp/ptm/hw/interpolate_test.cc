#include "ptm/hw/interpolate.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

namespace ptm::hw {
namespace {

std::vector<HeadSample> Ramp(int n, int64_t t0, int64_t dt, double pan_rate, double tilt_rate) {
  std::vector<HeadSample> s(n);
  for (int i = 0; i < n; ++i) {
    s[i].timestamp_ns = t0 + i * dt;
    s[i].pan_rad = 0.1 + pan_rate * (s[i].timestamp_ns - t0) * 1e-9;
    s[i].tilt_rad = -0.2 + tilt_rate * (s[i].timestamp_ns - t0) * 1e-9;
  }
  return s;
}

TEST(InterpolateHeadAngles, ExactForConstantVelocity) {
  const auto s = Ramp(10, 1'000'000, 1'000'000, 2.0, -1.0);  // 1 kHz samples
  for (int64_t t = 1'000'000; t <= 10'000'000; t += 123'457) {
    const InterpolatedAngles a = InterpolateHeadAngles(s, t);
    ASSERT_EQ(a.flag, InterpolationFlag::kOk) << t;
    EXPECT_NEAR(a.pan_rad, 0.1 + 2.0 * (t - 1'000'000) * 1e-9, 1e-12);
    EXPECT_NEAR(a.tilt_rad, -0.2 - 1.0 * (t - 1'000'000) * 1e-9, 1e-12);
  }
}

TEST(InterpolateHeadAngles, ErrorBoundForAcceleration) {
  // q = a t^2 / 2 sampled every dt: linear interpolation errs by at most a dt^2 / 8.
  const double acc = 300.0, dt = 4e-3;
  std::vector<HeadSample> s(20);
  for (int i = 0; i < 20; ++i) {
    s[i].timestamp_ns = static_cast<int64_t>(i * dt * 1e9);
    s[i].pan_rad = 0.5 * acc * std::pow(i * dt, 2);
  }
  double worst = 0;
  for (int64_t t = 0; t < s.back().timestamp_ns; t += 100'000) {
    const auto a = InterpolateHeadAngles(s, t);
    ASSERT_TRUE(a.usable());
    worst = std::max(worst, std::abs(a.pan_rad - 0.5 * acc * std::pow(t * 1e-9, 2)));
  }
  EXPECT_LE(worst, acc * dt * dt / 8 + 1e-12);
  EXPECT_GT(worst, 0.9 * acc * dt * dt / 8);  // and the bound is tight
}

TEST(InterpolateHeadAngles, FlagsExtrapolationGapsAndRange) {
  InterpolationOptions o;
  o.max_gap_ns = 5'000'000;
  o.max_extrapolation_ns = 2'000'000;
  auto s = Ramp(5, 0, 1'000'000, 1.0, 1.0);
  // Extrapolation a little past the end follows the last slope.
  auto a = InterpolateHeadAngles(s, 5'500'000, o);
  EXPECT_EQ(a.flag, InterpolationFlag::kExtrapolated);
  EXPECT_NEAR(a.pan_rad, 0.1 + 5.5e-3, 1e-12);
  a = InterpolateHeadAngles(s, -1'000'000, o);
  EXPECT_EQ(a.flag, InterpolationFlag::kExtrapolated);
  EXPECT_NEAR(a.pan_rad, 0.1 - 1e-3, 1e-12);
  // Too far.
  EXPECT_EQ(InterpolateHeadAngles(s, 7'000'000, o).flag, InterpolationFlag::kOutOfRange);
  EXPECT_EQ(InterpolateHeadAngles(s, -3'000'000, o).flag, InterpolationFlag::kOutOfRange);
  EXPECT_FALSE(InterpolateHeadAngles(s, 7'000'000, o).usable());
  EXPECT_TRUE(std::isnan(InterpolateHeadAngles(s, 7'000'000, o).pan_rad));
  // A gap (a fault) between samples.
  HeadSample late = s.back();
  late.timestamp_ns += 10'000'000;
  s.push_back(late);
  EXPECT_EQ(InterpolateHeadAngles(s, 8'000'000, o).flag, InterpolationFlag::kGap);
  EXPECT_EQ(InterpolateHeadAngles(s, 3'500'000, o).flag, InterpolationFlag::kOk);
  // Exact hit, empty, lone sample.
  EXPECT_EQ(InterpolateHeadAngles(s, 2'000'000, o).flag, InterpolationFlag::kOk);
  EXPECT_EQ(InterpolateHeadAngles(std::vector<HeadSample>{}, 0, o).flag, InterpolationFlag::kEmpty);
  EXPECT_EQ(InterpolateHeadAngles(std::vector<HeadSample>{s[0]}, 1, o).flag,
            InterpolationFlag::kOutOfRange);
  EXPECT_EQ(InterpolateHeadAngles(std::vector<HeadSample>{s[0]}, 0, o).flag, InterpolationFlag::kOk);
}

}  // namespace
}  // namespace ptm::hw

namespace ptm::hw {
namespace {

TEST(DriverClockSync, RecoversTheOffsetFromTheShortestRoundTripAndUnwraps) {
  const int64_t wrap = int64_t{1} << 32;  // ns here, for a quick wrap
  DriverClockSync sync(wrap, 64);
  EXPECT_FALSE(sync.ready());
  const int64_t offset = 123'456'789;  // host = driver + offset
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<int64_t> rtt(20'000, 2'000'000), frac(0, 1000);
  int64_t driver = wrap - 50'000'000;  // wraps during the run
  int64_t worst = 0;
  for (int i = 0; i < 400; ++i) {
    driver += 1'000'000;
    const int64_t rt = i == 100 ? 10'000 : rtt(rng);
    // The latch happened somewhere inside the request.
    const int64_t latch_host = driver + offset;
    const int64_t start = latch_host - rt * frac(rng) / 1000;
    sync.Add(start + rt / 2, rt, driver % wrap);
    ASSERT_TRUE(sync.ready());
    const int64_t err = std::llabs(sync.ToHost(driver % wrap) - latch_host);
    EXPECT_LE(err, sync.uncertainty_ns() + 1) << i;
    if (i > 100) worst = std::max(worst, err);
  }
  // The window picks short round trips: far below the typical 1 ms jitter of the midpoints.
  EXPECT_LT(worst, 200'000);
  EXPECT_THROW(DriverClockSync(0), std::invalid_argument);
}

}  // namespace
}  // namespace ptm::hw

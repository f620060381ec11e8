#include "ptm/reconstruct/encoder.h"

#include <cmath>

#include <gtest/gtest.h>

namespace ptm {
namespace {

EncoderTrack Linear(int64_t t0, int64_t dt, int n) {
  std::vector<EncoderSample> s;
  for (int i = 0; i < n; ++i) {
    const int64_t t = t0 + i * dt;
    s.push_back({t, 0.5 + 2e-9 * t, -0.1 + 1e-9 * t});
  }
  return EncoderTrack(s);
}

TEST(EncoderTrack, InterpolatesLinearMotionExactly) {
  const EncoderTrack track = Linear(1'000'000, 1'000'000, 100);  // 1 kHz
  for (int64_t t = 1'000'000; t <= 99'000'000; t += 333'333) {
    const HeadAngles a = track.At(t);
    ASSERT_TRUE(a.ok()) << t;
    EXPECT_NEAR(a.pan_rad, 0.5 + 2e-9 * t, 1e-12);
    EXPECT_NEAR(a.tilt_rad, -0.1 + 1e-9 * t, 1e-12);
  }
}

TEST(EncoderTrack, StatusOutsideTheSamples) {
  const EncoderTrack track = Linear(10'000'000, 1'000'000, 10);
  EXPECT_EQ(EncoderTrack().At(0).status, AngleStatus::kNoSamples);
  EXPECT_EQ(track.At(10'000'000 - 1'000'000).status, AngleStatus::kOk);  // held within 2 ms
  EXPECT_EQ(track.At(10'000'000 - 3'000'000).status, AngleStatus::kBeforeSamples);
  EXPECT_EQ(track.At(19'000'000 + 3'000'000).status, AngleStatus::kAfterSamples);
  EXPECT_EQ(track.At(19'000'000 + 1'000'000).status, AngleStatus::kOk);
}

TEST(EncoderTrack, GapAndNonFiniteSamples) {
  EncoderTrack gap({{0, 0, 0}, {1'000'000, 0, 0}, {50'000'000, 1, 1}});
  EXPECT_TRUE(gap.At(500'000).ok());
  EXPECT_EQ(gap.At(20'000'000).status, AngleStatus::kGap);
  EncoderTrack bad({{0, 0, 0}, {1'000'000, NAN, 0}, {2'000'000, 0, 0}});
  EXPECT_EQ(bad.At(500'000).status, AngleStatus::kNotFinite);
  EXPECT_STRNE(AngleStatusName(AngleStatus::kGap), "?");
}

TEST(EncoderTrack, RejectsUnsortedSamples) {
  try {
    EncoderTrack({{0, 0, 0}, {5, 0, 0}, {5, 0, 0}});
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sample 2"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace ptm

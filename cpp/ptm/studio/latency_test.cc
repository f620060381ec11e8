#include "ptm/studio/latency.h"

#include <gtest/gtest.h>

namespace ptm::studio {
namespace {

TEST(LatencyStats, PercentilesOfKnownSamples) {
  LatencyStats s;
  for (int i = 1; i <= 100; ++i) s.Add(i * 1000);
  EXPECT_EQ(s.count(), 100);
  EXPECT_EQ(s.max_ns(), 100000);
  EXPECT_NEAR(s.PercentileNs(0.5), 50500, 600);
  EXPECT_NEAR(s.PercentileNs(0.99), 99000, 1100);
  EXPECT_EQ(s.PercentileNs(0.0), 1000);
}

TEST(LatencyStats, RingKeepsTheMostRecentAndWindowResets) {
  LatencyStats s(10);
  for (int i = 0; i < 100; ++i) s.Add(i);
  EXPECT_EQ(s.count(), 100);
  EXPECT_GE(s.PercentileNs(0.0), 90);  // only the last 10 are retained
  EXPECT_EQ(s.max_ns(), 99);
  s.ResetWindow();
  EXPECT_EQ(s.WindowPercentileNs(0.5), 0);
  s.Add(7);
  EXPECT_EQ(s.WindowPercentileNs(0.5), 7);
}

}  // namespace
}  // namespace ptm::studio

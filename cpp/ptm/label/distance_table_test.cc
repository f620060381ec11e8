#include "ptm/label/distance_table.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace ptm::label {
namespace {

std::vector<double> RandomPoints(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1000, 1000);
  std::vector<double> xyz(3 * n);
  for (double& v : xyz) v = u(rng);
  return xyz;
}

TEST(DistanceTable, SortedAndComplete) {
  for (int n : {0, 1, 2, 3, 17, 48, 120}) {
    const std::vector<double> xyz = RandomPoints(n, n);
    DistanceTable t;
    t.Build(xyz.data(), n);
    ASSERT_EQ(t.num_pairs(), n * (n - 1) / 2);
    std::vector<int> seen(n * n, 0);
    for (int k = 0; k < t.num_pairs(); ++k) {
      const auto& p = t.pair(k);
      ASSERT_LT(p.i, p.j);
      if (k > 0) {
        ASSERT_LE(t.Bucket(t.pair(k - 1).d), t.Bucket(p.d));
      }
      const double dx = xyz[3 * p.i] - xyz[3 * p.j], dy = xyz[3 * p.i + 1] - xyz[3 * p.j + 1],
                   dz = xyz[3 * p.i + 2] - xyz[3 * p.j + 2];
      ASSERT_NEAR(p.d, std::sqrt(dx * dx + dy * dy + dz * dz), 1e-3);
      ASSERT_EQ(p.d, t.Distance(p.i, p.j));
      ASSERT_EQ(p.d, t.Distance(p.j, p.i));
      ++seen[p.i * n + p.j];
    }
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) ASSERT_EQ(seen[i * n + j], 1);
  }
}

TEST(DistanceTable, RangeMatchesBruteForce) {
  const int n = 60;
  const std::vector<double> xyz = RandomPoints(n, 7);
  DistanceTable t;
  t.Build(xyz.data(), n);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<float> u(0, 3000);
  for (int trial = 0; trial < 200; ++trial) {
    const float c = u(rng), tol = 5.0f * (trial % 4);
    const auto [first, last] = t.Range(c - tol, c + tol);
    int brute = 0, in_range = 0;
    for (const auto& p : t.pairs()) brute += (p.d >= c - tol && p.d <= c + tol);
    for (int k = first; k < last; ++k) {
      const float d = t.pair(k).d;
      in_range += d >= c - tol && d <= c + tol;
      // Only the end buckets may hold pairs outside [lo, hi].
      if (d < c - tol) {
        ASSERT_EQ(t.Bucket(d), t.Bucket(c - tol));
      }
      if (d > c + tol) {
        ASSERT_EQ(t.Bucket(d), t.Bucket(c + tol));
      }
    }
    ASSERT_EQ(in_range, brute);
  }
}

TEST(DistanceTable, DuplicatePointsAndTies) {
  std::vector<double> xyz = {0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0};
  DistanceTable t;
  t.Build(xyz.data(), 4);
  auto count = [&](float lo, float hi) {
    const auto [first, last] = t.Range(lo, hi);
    int c = 0;
    for (int k = first; k < last; ++k) c += t.pair(k).d >= lo && t.pair(k).d <= hi;
    return c;
  };
  EXPECT_EQ(count(0.0f, 0.0f), 1);
  EXPECT_EQ(count(0.999f, 1.001f), 4);
  EXPECT_EQ(count(5.0f, 6.0f), 0);
}

}  // namespace
}  // namespace ptm::label

#include "ptm/sim/occlusion.h"

#include <gtest/gtest.h>

#include <cmath>

namespace ptm::sim {
namespace {

using V = Eigen::Vector3d;
using Pts = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

TEST(SegmentSegmentDistance, KnownCases) {
  EXPECT_NEAR(SegmentSegmentDistance2(V(0, 0, 0), V(1, 0, 0), V(0.5, 1, -1), V(0.5, 1, 1)), 1.0,
              1e-12);
  EXPECT_NEAR(SegmentSegmentDistance2(V(0, 0, 0), V(1, 0, 0), V(2, 0, 0), V(3, 0, 0)), 1.0, 1e-12);
  EXPECT_NEAR(SegmentSegmentDistance2(V(0, 0, 0), V(1, 0, 0), V(0, 2, 0), V(1, 2, 0)), 4.0,
              1e-12);  // parallel
  EXPECT_NEAR(SegmentSegmentDistance2(V(0, 0, 0), V(0, 0, 0), V(0, 3, 0), V(0, 3, 0)), 9.0,
              1e-12);  // points
  EXPECT_NEAR(PointSegmentDistance2(V(0.5, 2, 0), V(0, 0, 0), V(1, 0, 0)), 4.0, 1e-12);
}

TEST(Capsule, HidesWhatIsBehindItOnly) {
  // A vertical capsule (a leg) from marker 0 to marker 1, radius 60 mm at x = 0.
  Pts pts(5, 3);
  pts << 0, 0, 0,     // 0: ankle
      0, 0, 800,      // 1: hip
      0, 400, 400,    // 2: behind the leg as seen from the camera at y = -3000
      0, -55, 400,    // 3: on the front surface (inside the capsule)
      500, 400, 400;  // 4: beside it
  std::vector<Capsule> caps = {{{0}, {1}, 60.0}};
  const auto placed = PlaceCapsules(caps, pts);
  ASSERT_EQ(placed.size(), 1u);
  const V eye(0, -3000, 400);
  EXPECT_FALSE(CapsuleHides(placed[0], eye, pts.row(0).transpose(), 0));  // defines the capsule
  EXPECT_TRUE(CapsuleHides(placed[0], eye, pts.row(2).transpose(), 2));
  EXPECT_FALSE(CapsuleHides(placed[0], eye, pts.row(3).transpose(), 3));  // inside: exempt
  EXPECT_FALSE(CapsuleHides(placed[0], eye, pts.row(4).transpose(), 4));
  // Seen from behind, marker 2 is in front of the leg.
  EXPECT_FALSE(CapsuleHides(placed[0], V(0, 3000, 400), pts.row(2).transpose(), 2));
}

TEST(Capsule, EndsAreMeansAndMissingEndsDropTheCapsule) {
  Pts pts(3, 3);
  pts << -100, 0, 0, 100, 0, 0, 0, 0, 1000;
  std::vector<Capsule> caps = {{{0, 1}, {2}, 50.0}};
  auto placed = PlaceCapsules(caps, pts);
  ASSERT_EQ(placed.size(), 1u);
  EXPECT_TRUE(placed[0].a.isApprox(V(0, 0, 0)));
  pts.row(2).setConstant(NAN);
  EXPECT_TRUE(PlaceCapsules(caps, pts).empty());
  pts.row(0).setConstant(NAN);
  pts.row(2) << 0, 0, 1000;
  placed = PlaceCapsules(caps, pts);
  ASSERT_EQ(placed.size(), 1u);
  EXPECT_TRUE(placed[0].a.isApprox(V(100, 0, 0)));  // mean of the visible end markers
}

}  // namespace
}  // namespace ptm::sim

#include "ptm/geometry/intrinsics.h"

#include <random>

#include <gtest/gtest.h>

namespace ptm {
namespace {

struct LensCase {
  const char* name;
  double k1, k2, p1, p2;
};

class IntrinsicsRoundTrip : public ::testing::TestWithParam<LensCase> {
 protected:
  Intrinsics Make() const {
    Intrinsics in;
    in.alpha = 600.0;
    in.cx = 251.3;
    in.cy = 259.8;
    in.k1 = GetParam().k1;
    in.k2 = GetParam().k2;
    in.p1 = GetParam().p1;
    in.p2 = GetParam().p2;
    return in;
  }
};

// Every pixel of a dense grid over the whole image (corners included) unprojects to a ray that
// projects back to the same pixel within 1e-6 px.
TEST_P(IntrinsicsRoundTrip, UnprojectThenProjectIsIdentityOverWholeImage) {
  const Intrinsics in = Make();
  double worst = 0;
  for (double v = -0.5; v <= in.height - 0.5; v += 5.3) {
    for (double u = -0.5; u <= in.width - 0.5; u += 5.3) {
      Eigen::Vector3d ray;
      ASSERT_TRUE(Unproject(in, {u, v}, &ray)) << u << "," << v;
      EXPECT_NEAR(ray.norm(), 1.0, 1e-12);
      Eigen::Vector2d px;
      ASSERT_TRUE(Project(in, ray * 3000.0, &px));
      worst = std::max(worst, (px - Eigen::Vector2d(u, v)).norm());
    }
  }
  EXPECT_LT(worst, 1e-6);
}

// Random camera-frame points in the field of view: project then unproject gives back the
// direction.
TEST_P(IntrinsicsRoundTrip, ProjectThenUnprojectRecoversDirection) {
  const Intrinsics in = Make();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(-0.4, 0.4), depth(500, 6000);
  for (int i = 0; i < 2000; ++i) {
    const double z = depth(rng);
    const Eigen::Vector3d p(uni(rng) * z, uni(rng) * z, z);
    Eigen::Vector2d px;
    ASSERT_TRUE(Project(in, p, &px));
    Eigen::Vector3d ray;
    ASSERT_TRUE(Unproject(in, px, &ray));
    EXPECT_LT((ray - p.normalized()).norm(), 1e-10);
  }
}

INSTANTIATE_TEST_SUITE_P(Lenses, IntrinsicsRoundTrip,
                         ::testing::Values(LensCase{"pinhole", 0, 0, 0, 0},
                                           LensCase{"barrel", -0.25, 0.08, 0, 0},
                                           LensCase{"pincushion", 0.12, 0.02, 0, 0},
                                           LensCase{"tangential", -0.2, 0.05, 1e-3, -8e-4}),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(Intrinsics, MatchesOpenCvFormulaAtAKnownPoint) {
  Intrinsics in;
  in.alpha = 500;
  in.cx = 250;
  in.cy = 260;
  in.k1 = -0.2;
  in.k2 = 0.05;
  in.p1 = 0.001;
  in.p2 = -0.002;
  const Eigen::Vector3d p(100, -50, 1000);
  Eigen::Vector2d px;
  ASSERT_TRUE(Project(in, p, &px));
  // Hand-evaluated from OpenCV's documented model.
  const double x = 0.1, y = -0.05, r2 = x * x + y * y;
  const double radial = 1 - 0.2 * r2 + 0.05 * r2 * r2;
  const double xd = x * radial + 2 * 0.001 * x * y + -0.002 * (r2 + 2 * x * x);
  const double yd = y * radial + 0.001 * (r2 + 2 * y * y) + 2 * -0.002 * x * y;
  EXPECT_NEAR(px.x(), 500 * xd + 250, 1e-12);
  EXPECT_NEAR(px.y(), 500 * yd + 260, 1e-12);
}

TEST(Intrinsics, PointBehindCameraDoesNotProject) {
  Intrinsics in;
  Eigen::Vector2d px(1, 2);
  EXPECT_FALSE(Project(in, {0, 0, -10}, &px));
  EXPECT_FALSE(Project(in, {0, 0, 0}, &px));
  EXPECT_EQ(px, Eigen::Vector2d(1, 2));
}

TEST(Intrinsics, ValidityNamesTheProblem) {
  Intrinsics in;
  std::string why;
  EXPECT_TRUE(in.IsValid(&why));
  in.alpha = -3;
  EXPECT_FALSE(in.IsValid(&why));
  EXPECT_NE(why.find("alpha"), std::string::npos);
  in.alpha = std::nan("");
  EXPECT_FALSE(in.IsValid(&why));
}

TEST(Intrinsics, ParamsRoundTrip) {
  Intrinsics in;
  in.k1 = 0.3;
  in.p2 = 0.01;
  const auto p = in.ToParams();
  const Intrinsics back = Intrinsics::FromParams(p.data(), in.width, in.height);
  EXPECT_EQ(back.ToParams(), p);
}

}  // namespace
}  // namespace ptm

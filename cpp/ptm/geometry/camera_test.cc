#include "ptm/geometry/camera.h"

#include <random>

#include <gtest/gtest.h>

namespace ptm {
namespace {

Camera MakeCamera() {
  Intrinsics in;
  in.alpha = 560;
  in.k1 = -0.18;
  in.k2 = 0.04;
  in.p1 = 4e-4;
  in.p2 = -3e-4;
  return Camera("cam0", in, PanTiltHead::CeilingMounted({-2500, 0, 3000}, 0.0));
}

TEST(Camera, ProjectOfUnprojectedRayPointsIsIdentity) {
  Camera cam = MakeCamera();
  cam.SetAngles(0.1, 0.6);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, 511), depth(1000, 5000);
  PointsX2 px(500, 2);
  for (int i = 0; i < 500; ++i) px.row(i) << u(rng), u(rng);
  PointsX3 dirs;
  cam.Unproject(px, &dirs);
  PointsX3 pts(500, 3);
  for (int i = 0; i < 500; ++i)
    pts.row(i) = cam.Center().transpose() + depth(rng) * dirs.row(i);
  PointsX2 back;
  Eigen::Matrix<bool, Eigen::Dynamic, 1> valid, in_image;
  cam.Project(pts, &back, &valid, &in_image);
  EXPECT_TRUE(valid.all());
  EXPECT_TRUE(in_image.all());
  EXPECT_LT((back - px).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(Camera, PointsBehindAreInvalidAndNaN) {
  const Camera cam = MakeCamera();
  PointsX3 pts(2, 3);
  pts << 0, 0, 3000,  // behind: camera at x = -2500 looks along +x
      -4000, 0, 3000;
  pts(0, 0) = 0;
  PointsX2 px;
  Eigen::Matrix<bool, Eigen::Dynamic, 1> valid;
  cam.Project(pts, &px, &valid);
  EXPECT_TRUE(valid(0));
  EXPECT_FALSE(valid(1));
  EXPECT_TRUE(std::isnan(px(1, 0)));
}

TEST(Camera, UnprojectNaNPixelGivesNaNRay) {
  const Camera cam = MakeCamera();
  PointsX2 px(1, 2);
  px << std::nan(""), 3;
  PointsX3 d;
  cam.Unproject(px, &d);
  EXPECT_TRUE(std::isnan(d(0, 0)));
}

}  // namespace
}  // namespace ptm

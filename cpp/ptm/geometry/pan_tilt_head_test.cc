#include "ptm/geometry/pan_tilt_head.h"

#include <random>

#include <gtest/gtest.h>

namespace ptm {
namespace {

// A head with every parameter perturbed away from the ideal (offset axes, tilted mount).
PanTiltHead RandomHead(std::mt19937& rng) {
  std::normal_distribution<double> small(0.0, 0.02), mm(0.0, 15.0);
  std::uniform_real_distribution<double> yaw(-M_PI, M_PI);
  PanTiltHead h = PanTiltHead::CeilingMounted({mm(rng) + 2500, mm(rng) - 2500, 3000}, yaw(rng));
  h.base_rotation += Eigen::Vector3d(small(rng), small(rng), small(rng));
  h.pan = DhLink{small(rng), small(rng), mm(rng), mm(rng)};
  h.tilt.theta_offset += small(rng);
  h.tilt.alpha += small(rng);
  h.tilt.d += mm(rng);
  h.tilt.a += mm(rng);
  h.mount_rotation += Eigen::Vector3d(small(rng), small(rng), small(rng));
  h.mount_translation += Eigen::Vector3d(mm(rng), mm(rng), mm(rng));
  h.pan_limits = {-M_PI, M_PI};
  h.tilt_limits = {-0.3, 1.5};
  return h;
}

Eigen::Matrix4d Hom(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = t;
  return T;
}
Eigen::Matrix4d Trans(double x, double y, double z) {
  return Hom(Eigen::Matrix3d::Identity(), {x, y, z});
}
Eigen::Matrix4d Rot(const Eigen::Vector3d& axis, double angle) {
  return Hom(Eigen::AngleAxisd(angle, axis).toRotationMatrix(), Eigen::Vector3d::Zero());
}
Eigen::Matrix4d FromAngleAxis(const Eigen::Vector3d& aa, const Eigen::Vector3d& t) {
  const double n = aa.norm();
  const Eigen::Matrix3d R =
      n > 0 ? Eigen::AngleAxisd(n, aa / n).toRotationMatrix() : Eigen::Matrix3d::Identity();
  return Hom(R, t);
}

// The DH pose equals an independent composition of 4x4 elementary rotations and translations
// (Eigen's AngleAxis, not the library's Rodrigues), over random heads and joint angles.
TEST(PanTiltHead, PoseEqualsElementaryComposition) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> q(-3.0, 3.0);
  for (int trial = 0; trial < 200; ++trial) {
    const PanTiltHead h = RandomHead(rng);
    const double pan = q(rng), tilt = q(rng);
    const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Z = Eigen::Vector3d::UnitZ();
    const Eigen::Matrix4d expected =
        FromAngleAxis(h.base_rotation, h.base_translation) *                       //
        Rot(X, h.pan.alpha) * Trans(h.pan.a, 0, 0) * Rot(Z, pan + h.pan.theta_offset) *
        Trans(0, 0, h.pan.d) *                                                     //
        Rot(X, h.tilt.alpha) * Trans(h.tilt.a, 0, 0) * Rot(Z, tilt + h.tilt.theta_offset) *
        Trans(0, 0, h.tilt.d) *                                                    //
        FromAngleAxis(h.mount_rotation, h.mount_translation);
    const Rigidd got = h.WorldFromCam(pan, tilt);
    EXPECT_LT((got.R - expected.topLeftCorner<3, 3>()).norm(), 1e-12);
    EXPECT_LT((got.t - expected.topRightCorner<3, 1>()).norm(), 1e-9);
    const Rigidd inv = h.CamFromWorld(pan, tilt);
    EXPECT_LT((inv.R * got.R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  }
}

TEST(PanTiltHead, ParamsRoundTrip) {
  std::mt19937 rng(3);
  const PanTiltHead h = RandomHead(rng);
  PanTiltHead back;
  back.SetParams(h.ToParams().data());
  EXPECT_EQ(back.ToParams(), h.ToParams());
}

TEST(PanTiltHead, CeilingMountedLooksHorizontalAtZeroAndDownWithPositiveTilt) {
  const PanTiltHead h = PanTiltHead::CeilingMounted({0, 0, 3000}, 0.0);
  const Rigidd w0 = h.WorldFromCam(0, 0);
  EXPECT_LT((w0.R.col(2) - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);  // optical axis along +x
  EXPECT_LT((w0.R.col(1) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);  // image down = world down
  EXPECT_NEAR(w0.R.determinant(), 1.0, 1e-12);
  const Rigidd w1 = h.WorldFromCam(0, 0.5);
  EXPECT_LT(w1.R.col(2).z(), -0.4);  // looks down
  const Rigidd w2 = h.WorldFromCam(M_PI / 2, 0);
  EXPECT_LT((w2.R.col(2) - Eigen::Vector3d(0, -1, 0)).norm(), 1e-12);  // pan about the down axis
}

// Inverse pointing puts the target on the optical axis within 1e-9 rad, for random imperfect
// heads and random targets in the room.
TEST(AimAt, PutsTargetOnOpticalAxis) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> x(-2500, 2500), z(0, 2000);
  int solved = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const PanTiltHead h = RandomHead(rng);
    const Eigen::Vector3d target(x(rng), x(rng), z(rng));
    const AimResult r = AimAt(h, target);
    ASSERT_TRUE(r.ok) << r.why << " trial " << trial;
    ++solved;
    const Eigen::Vector3d c = h.CamFromWorld(r.pan, r.tilt) * target;
    EXPECT_GT(c.z(), 0);
    EXPECT_LT(std::atan2(std::hypot(c.x(), c.y()), c.z()), 1e-9);
    EXPECT_LT(r.error_rad, 1e-9);
    EXPECT_TRUE(h.pan_limits.Contains(r.pan));
    EXPECT_TRUE(h.tilt_limits.Contains(r.tilt));
  }
  EXPECT_EQ(solved, 300);
}

TEST(AimAt, RespectsJointLimits) {
  PanTiltHead h = PanTiltHead::CeilingMounted({0, 0, 3000}, 0.0);
  h.pan_limits = {-0.5, 0.5};
  h.tilt_limits = {0.0, 1.4};
  // Straight behind the head: needs pan = pi, outside the limits.
  const AimResult behind = AimAt(h, {-2000, 0, 1000});
  EXPECT_FALSE(behind.ok);
  EXPECT_FALSE(behind.why.empty());
  const AimResult front = AimAt(h, {2000, 300, 1000});
  EXPECT_TRUE(front.ok) << front.why;
}

TEST(AimAt, PrefersSolutionNearHint) {
  const PanTiltHead h = PanTiltHead::CeilingMounted({0, 0, 3000}, 0.0);
  PanTiltHead wide = h;
  wide.tilt_limits = {-M_PI, M_PI};
  const Eigen::Vector3d target(1000, 1000, 0);
  // The pan axis points down, so a positive pan turns the view from world +x towards world -y.
  const AimResult a = AimAt(wide, target, -0.8, 0.5);
  const AimResult b = AimAt(wide, target, -0.8 + M_PI, M_PI - 0.5);
  ASSERT_TRUE(a.ok && b.ok);
  EXPECT_NEAR(a.pan, -M_PI / 4, 1e-9);
  EXPECT_NEAR(b.pan, 3 * M_PI / 4, 1e-9);
  EXPECT_GT(std::abs(a.pan - b.pan), 1.0);  // the other branch
}

TEST(PanTiltHead, ValidityCatchesReversedLimits) {
  PanTiltHead h;
  h.tilt_limits = {1.0, -1.0};
  std::string why;
  EXPECT_FALSE(h.IsValid(&why));
  EXPECT_NE(why.find("tilt"), std::string::npos);
}

}  // namespace
}  // namespace ptm

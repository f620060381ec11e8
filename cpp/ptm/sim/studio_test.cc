#include "ptm/sim/studio.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <vector>

namespace ptm::sim {
namespace {

struct Rig {
  std::vector<Camera> cameras;
  std::vector<MotorPair> motors;
  std::vector<Eigen::Vector2d> home;
};

// n ceiling cameras on a 2.5 m circle at 3 m, aimed at (0, 0, 1000), with real distortion.
Rig MakeRig(int n) {
  Rig rig;
  for (int i = 0; i < n; ++i) {
    const double phi = 2.0 * M_PI * i / n;
    PanTiltHead head = PanTiltHead::CeilingMounted(
        Eigen::Vector3d(2500 * std::cos(phi), 2500 * std::sin(phi), 3000), phi + M_PI);
    Intrinsics in;
    in.alpha = 600;
    in.cx = 256.3;
    in.cy = 254.1;
    in.k1 = -0.12;
    in.k2 = 0.03;
    in.p1 = 2e-4;
    in.p2 = -1e-4;
    const AimResult aim = AimAt(head, Eigen::Vector3d(0, 0, 1000), 0.0, 0.5);
    EXPECT_TRUE(aim.ok) << aim.why;
    rig.cameras.emplace_back("cam" + std::to_string(i), in, head);
    rig.motors.push_back({MotorAxisOptions{}, MotorAxisOptions{}});
    rig.home.emplace_back(aim.pan, aim.tilt);
  }
  return rig;
}

SimStudioOptions NoiseFree() {
  SimStudioOptions o;
  o.render.read_noise_dn = 0.0;
  o.render.background_dn = 6.0;
  return o;
}

SimStudio MakeStudio(int n, SimStudioOptions o, std::vector<Capsule> caps = {}) {
  Rig r = MakeRig(n);
  return SimStudio(r.cameras, r.motors, r.home, o, caps);
}

Eigen::Vector2d Centroid(const uint8_t* img, int w, const Eigen::Vector2d& at, int half,
                         double bg) {
  double s = 0, su = 0, sv = 0;
  const int u = static_cast<int>(std::lround(at.x())), v = static_cast<int>(std::lround(at.y()));
  for (int y = v - half; y <= v + half; ++y)
    for (int x = u - half; x <= u + half; ++x) {
      const double i = img[y * w + x] - bg;
      s += i;
      su += i * x;
      sv += i * y;
    }
  return {su / s, sv / s};
}

double MaxAround(const uint8_t* img, int w, const Eigen::Vector2d& at, int half) {
  int m = 0;
  const int u = static_cast<int>(std::lround(at.x())), v = static_cast<int>(std::lround(at.y()));
  for (int y = v - half; y <= v + half; ++y)
    for (int x = u - half; x <= u + half; ++x) m = std::max<int>(m, img[y * w + x]);
  return m;
}

TEST(SimStudio, TruthIsTheGeometryCoreProjection) {
  SimStudio s = MakeStudio(3, NoiseFree());
  PointsX3 pts(3, 3);
  pts << 0, 0, 1000, 300, -200, 1400, -250, 150, 100;
  std::vector<uint8_t> img;
  FrameTruth t;
  s.RenderFrame(0, pts, nullptr, nullptr, &img, &t, nullptr);
  ASSERT_EQ(t.cameras.size(), 3u);
  for (int c = 0; c < 3; ++c) {
    Camera cam = s.camera(c);
    cam.SetAngles(t.cameras[c].pan_rad, t.cameras[c].tilt_rad);
    PointsX2 px;
    Eigen::Matrix<bool, Eigen::Dynamic, 1> valid;
    cam.Project(pts, &px, &valid);
    for (int i = 0; i < 3; ++i) {
      EXPECT_TRUE(valid[i]);
      EXPECT_NEAR((px.row(i) - t.cameras[c].pixels.row(i)).norm(), 0.0, 1e-9);
      EXPECT_TRUE(t.cameras[c].flags[i] & kDrawn) << "camera " << c << " marker " << i;
    }
    EXPECT_TRUE(t.cameras[c].cam_from_world.R.isApprox(cam.cam_from_world().R));
  }
}

TEST(SimStudio, BlobCentroidMatchesProjectionWithinTwoHundredthsOfAPixel) {
  SimStudioOptions o = NoiseFree();
  o.peak_dn_at_reference = 150;  // unsaturated at ~3 m
  SimStudio s = MakeStudio(2, o);
  std::vector<uint8_t> img;
  FrameTruth t;
  double worst = 0.0;
  int measured = 0;
  for (int k = 0; k < 40; ++k) {
    PointsX3 pts(1, 3);
    pts << -600 + 30 * k, 400 - 20 * k, 300 + 25 * k;  // across the image, various sub-pixels
    s.RenderFrame(k, pts, nullptr, nullptr, &img, &t, nullptr);
    for (int c = 0; c < 2; ++c) {
      const CameraTruth& ct = t.cameras[c];
      if (!(ct.flags[0] & kDrawn)) continue;
      const Eigen::Vector2d px = ct.pixels.row(0).transpose();
      if (px.minCoeff() < 8 || px.maxCoeff() > 503) continue;
      const Eigen::Vector2d cen = Centroid(img.data() + c * 512 * 512, 512, px, 6, 6.0);
      worst = std::max(worst, (cen - px).norm());
      ++measured;
    }
  }
  EXPECT_GE(measured, 60);
  EXPECT_LT(worst, 0.02);
}

TEST(SimStudio, BodyOccludedMarkerIsNotDrawn) {
  // A capsule (markers 1-2) across camera 0's line of sight to marker 0.
  Rig rig = MakeRig(2);
  SimStudioOptions o = NoiseFree();
  Camera probe = rig.cameras[0];
  probe.SetAngles(rig.home[0].x(), rig.home[0].y());
  const Eigen::Vector3d target(0, 0, 1000);
  const Eigen::Vector3d mid = 0.5 * (probe.Center() + target);
  const Eigen::Vector3d across =
      (probe.Center() - target).cross(Eigen::Vector3d::UnitZ()).normalized();
  PointsX3 pts(3, 3);
  pts.row(0) = target.transpose();
  pts.row(1) = (mid - 300 * across).transpose();
  pts.row(2) = (mid + 300 * across).transpose();
  SimStudio s(rig.cameras, rig.motors, rig.home, o, {{{1}, {2}, 80.0}});
  std::vector<uint8_t> img;
  FrameTruth t;
  s.RenderFrame(0, pts, nullptr, nullptr, &img, &t, nullptr);
  const CameraTruth& c0 = t.cameras[0];
  EXPECT_TRUE(c0.flags[0] & kInView);
  EXPECT_TRUE(c0.flags[0] & kOccludedByBody);
  EXPECT_FALSE(c0.flags[0] & kDrawn);
  EXPECT_EQ(MaxAround(img.data(), 512, c0.pixels.row(0).transpose(), 3), 6);
  // The opposite camera sees it.
  const CameraTruth& c1 = t.cameras[1];
  EXPECT_TRUE(c1.flags[0] & kDrawn);
  EXPECT_GT(MaxAround(img.data() + 512 * 512, 512, c1.pixels.row(0).transpose(), 1), 100);
}

TEST(SimStudio, MarkerBehindAnotherMarkerIsNotDrawn) {
  Rig rig = MakeRig(1);
  Camera probe = rig.cameras[0];
  probe.SetAngles(rig.home[0].x(), rig.home[0].y());
  const Eigen::Vector3d far(0, 0, 1000);
  const Eigen::Vector3d near = far + 0.3 * (probe.Center() - far);
  PointsX3 pts(2, 3);
  pts.row(0) = far.transpose();
  pts.row(1) = near.transpose();
  SimStudio s(rig.cameras, rig.motors, rig.home, NoiseFree());
  std::vector<uint8_t> img;
  FrameTruth t;
  s.RenderFrame(0, pts, nullptr, nullptr, &img, &t, nullptr);
  EXPECT_TRUE(t.cameras[0].flags[0] & kOccludedByMarker);
  EXPECT_FALSE(t.cameras[0].flags[0] & kDrawn);
  EXPECT_TRUE(t.cameras[0].flags[1] & kDrawn);
  EXPECT_GT(t.cameras[0].radius_px[1], t.cameras[0].radius_px[0]);
}

TEST(SimStudio, MissingBehindAndOutsideAreNotDrawn) {
  SimStudio s = MakeStudio(1, NoiseFree());
  Camera probe = s.camera(0);
  PointsX3 pts(3, 3);
  pts.row(0).setConstant(NAN);  // a gap
  pts.row(1) = (2.0 * s.camera(0).head().base_translation - Eigen::Vector3d(0, 0, 1000))
                   .transpose();  // behind
  pts.row(2) << 0, 6000, 0;       // far outside the image
  std::vector<uint8_t> img;
  FrameTruth t;
  s.RenderFrame(0, pts, nullptr, nullptr, &img, &t, nullptr);
  EXPECT_EQ(t.cameras[0].flags[0], kMissing);
  EXPECT_FALSE(t.cameras[0].flags[1] & kInView);
  EXPECT_FALSE(t.cameras[0].flags[2] & kInView);
  for (uint8_t v : img) ASSERT_EQ(v, 6);
}

void RunStudio(uint64_t seed, std::vector<uint8_t>* all, std::vector<EncoderSample>* log) {
  SimStudioOptions o;
  o.seed = seed;
  o.random_ghosts_per_frame = 2.0;
  o.render.hot_pixel_fraction = 1e-4;
  o.render.motion_blur_samples = 4;
  SimStudio s = MakeStudio(3, o);
  std::vector<uint8_t> img;
  FrameTruth t;
  for (int k = 0; k < 12; ++k) {
    PointsX3 pts(4, 3);
    for (int i = 0; i < 4; ++i) pts.row(i) << 100 * i + 20 * k, -50 * i, 800 + 100 * i;
    PointsX3 open = pts, close = pts;
    open.col(0).array() -= 2.0;
    close.col(0).array() += 2.0;
    for (int c = 0; c < 3; ++c) s.SetTarget(c, 0.01 * k, 0.6);
    s.RenderFrame(k, pts, &open, &close, &img, &t, log);
    all->insert(all->end(), img.begin(), img.end());
  }
}

TEST(SimStudio, TwoRunsWithOneSeedAreByteIdentical) {
  std::vector<uint8_t> a, b, c;
  std::vector<EncoderSample> la, lb, lc;
  RunStudio(42, &a, &la);
  RunStudio(42, &b, &lb);
  RunStudio(43, &c, &lc);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_TRUE(a == b);
  EXPECT_FALSE(a == c);
  ASSERT_EQ(la.size(), lb.size());
  for (size_t i = 0; i < la.size(); ++i) {
    EXPECT_EQ(la[i].timestamp_ns, lb[i].timestamp_ns);
    EXPECT_EQ(la[i].pan_counts, lb[i].pan_counts);
    EXPECT_EQ(la[i].tilt_counts, lb[i].tilt_counts);
  }
}

TEST(SimStudio, GenlockedTimestampsAndEncoderLog) {
  SimStudioOptions o = NoiseFree();
  SimStudio s = MakeStudio(2, o);
  std::vector<uint8_t> img;
  FrameTruth t;
  std::vector<EncoderSample> log;
  PointsX3 pts(1, 3);
  pts << 0, 0, 1000;
  const double pan0 = s.unit(0).pan().angle_rad();
  s.SetTarget(0, pan0 + 0.2, s.unit(0).tilt().angle_rad());
  for (int k = 0; k < 262; ++k) s.RenderFrame(k, pts, nullptr, nullptr, &img, &t, &log);
  EXPECT_EQ(t.timestamp_ns, std::llround(261 * 1e9 / 262));
  EXPECT_EQ(s.unit(0).pan().timestamp_ns(), t.timestamp_ns);
  EXPECT_DOUBLE_EQ(t.cameras[0].pan_rad, s.unit(0).pan().angle_rad());
  EXPECT_NEAR(t.cameras[0].pan_rad, pan0 + 0.2, 1e-4);  // arrived within the second
  EXPECT_EQ(t.cameras[0].pan_encoder.timestamp_ns, t.timestamp_ns);
  // 1 kHz log, both heads, from t = 0 to t_261 (996.2 ms): 997 samples each.
  ASSERT_EQ(log.size(), 2u * 997u);
  for (size_t i = 0; i < log.size(); ++i) {
    EXPECT_EQ(log[i].timestamp_ns, static_cast<int64_t>(i / 2) * 1000000);
    EXPECT_EQ(log[i].camera, static_cast<int>(i % 2));
  }
  EXPECT_THROW(s.RenderFrame(100, pts, nullptr, nullptr, &img, &t, &log), std::invalid_argument);
}

TEST(SimStudio, HeadSlewBlursTheBlobAlongTheMotion) {
  SimStudioOptions o = NoiseFree();
  o.render.motion_blur_samples = 16;
  o.exposure_us = 1000;
  o.peak_dn_at_reference = 150;
  SimStudio s = MakeStudio(1, o);
  PointsX3 pts(1, 3);
  pts << 0, 0, 1000;
  std::vector<uint8_t> img;
  FrameTruth t;
  s.RenderFrame(0, pts, nullptr, nullptr, &img, &t, nullptr);
  const double pan0 = t.cameras[0].pan_rad;
  s.SetTarget(0, pan0 + 0.25, t.cameras[0].tilt_rad);  // slew: ~8 rad/s cruise
  int k = 1;
  // Render until the head cruises at >= 6 rad/s, the marker still near the image centre.
  while (s.unit(0).pan().velocity_rad_s() < 6.0 && k < 30)
    s.RenderFrame(k++, pts, nullptr, nullptr, &img, &t, nullptr);
  ASSERT_GE(s.unit(0).pan().velocity_rad_s(), 6.0);
  s.RenderFrame(k, pts, nullptr, nullptr, &img, &t, nullptr);
  ASSERT_TRUE(t.cameras[0].flags[0] & kDrawn);
  const Eigen::Vector2d px = t.cameras[0].pixels.row(0).transpose();
  // Second moments of the blob: long along the motion, the width of a disk across it.
  double sw = 0, su = 0, sv = 0, suu = 0, svv = 0, suv = 0;
  const int u0 = static_cast<int>(std::lround(px.x())), v0 = static_cast<int>(std::lround(px.y()));
  for (int y = v0 - 10; y <= v0 + 10; ++y)
    for (int x = u0 - 10; x <= u0 + 10; ++x) {
      const double w = img[y * 512 + x] - 6.0;
      sw += w;
      su += w * x;
      sv += w * y;
      suu += w * x * x;
      svv += w * y * y;
      suv += w * x * y;
    }
  const Eigen::Vector2d c(su / sw, sv / sw);
  Eigen::Matrix2d cov;
  cov << suu / sw - c.x() * c.x(), suv / sw - c.x() * c.y(), suv / sw - c.x() * c.y(),
      svv / sw - c.y() * c.y();
  const Eigen::Vector2d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov).eigenvalues();
  // Expected smear: the image speed of the marker (d pixel / d pan x pan rate) over the exposure.
  Camera probe = s.camera(0);
  Eigen::Vector2d pa, pb;
  probe.SetAngles(t.cameras[0].pan_rad - 1e-5, t.cameras[0].tilt_rad);
  ASSERT_TRUE(
      Project(probe.intrinsics(), probe.cam_from_world() * Eigen::Vector3d(0, 0, 1000), &pa));
  probe.SetAngles(t.cameras[0].pan_rad + 1e-5, t.cameras[0].tilt_rad);
  ASSERT_TRUE(
      Project(probe.intrinsics(), probe.cam_from_world() * Eigen::Vector3d(0, 0, 1000), &pb));
  const double smear_px = (pb - pa).norm() / 2e-5 * s.unit(0).pan().velocity_rad_s() * 1e-3;
  ASSERT_GT(smear_px, 2.0);
  // A uniform smear of length L adds L^2 / 12 to the variance along the motion.
  EXPECT_NEAR(ev(1) - ev(0), smear_px * smear_px / 12.0, 0.2 * smear_px * smear_px / 12.0)
      << "eigenvalues " << ev.transpose() << ", smear " << smear_px << " px";
  // Symmetric about the mid-exposure position (constant velocity through t_k).
  EXPECT_LT((c - px).norm(), 0.15);
}

TEST(SimStudio, MarkerPeakFallsWithDistance) {
  SimStudioOptions o = NoiseFree();
  o.peak_dn_at_reference = 60;
  SimStudio s = MakeStudio(1, o);
  Camera probe = s.camera(0);
  const Eigen::Vector3d far(0, 0, 1000);
  PointsX3 pts(2, 3);
  pts.row(0) = far.transpose();
  pts.row(1) = (far + 0.5 * (probe.Center() - far) + Eigen::Vector3d(0, 300, 0)).transpose();
  std::vector<uint8_t> img;
  FrameTruth t;
  s.RenderFrame(0, pts, nullptr, nullptr, &img, &t, nullptr);
  const CameraTruth& ct = t.cameras[0];
  ASSERT_TRUE(ct.flags[0] & kDrawn);
  ASSERT_TRUE(ct.flags[1] & kDrawn);
  EXPECT_GT(MaxAround(img.data(), 512, ct.pixels.row(1).transpose(), 1),
            MaxAround(img.data(), 512, ct.pixels.row(0).transpose(), 1) + 40);
}

TEST(SimStudioOptions, CheckNamesTheField) {
  SimStudioOptions o;
  o.exposure_us = 10000;  // longer than the 3.8 ms frame
  std::string why;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("exposure_us"), std::string::npos);
}

}  // namespace
}  // namespace ptm::sim

#include "ptm/calib/wand_calibration.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "ptm/calib/sweep_simulator.h"
#include "ptm/calib/wand_simulator.h"

namespace ptm {
namespace {

double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a * b.transpose()).angle() * 180.0 / M_PI;
}

// Calibrates the scene and puts the result in the world frame with the L-frame.
WandCalibrationSummary CalibrateScene(const WandScene& s) {
  WandCalibrationSummary r = CalibrateWand(s.initial, s.wand, s.sightings, WandCalibrationOptions());
  if (r.status != CalibStatus::kSuccess) return r;
  const PointsX3 floor = TriangulateStaticMarkers(r.cameras, s.floor_centroids);
  const FloorAlignment a = AlignFloorFrame(s.floor_model, floor);
  EXPECT_TRUE(a.ok) << a.message;
  ApplyWorldFrame(a.world_from_calib, &r.cameras);
  return r;
}

TEST(DetectWand, FindsTheWandInEitherOrderAmongGhosts) {
  WandModel wand{{0.0, 60.0, 200.0, 300.0, 500.0}};
  // A wand seen obliquely: positions along the image line follow a projective map of the offsets.
  PointsX2 c(7, 2);
  const Eigen::Vector2d a(100, 120), dir = Eigen::Vector2d(3, 1).normalized();
  for (int k = 0; k < 5; ++k) {
    const double s = wand.offsets_mm[k];
    const double t = 300.0 * s / (500.0 + 0.4 * (s - 250.0));  // projective in s
    c.row(4 - k) = (a + t * dir).transpose();
  }
  c.row(5) << 400, 30;
  c.row(6) << 20, 480;
  const auto found = DetectWand(c, wand, WandDetectionOptions());
  ASSERT_TRUE(found.has_value());
  EXPECT_NEAR((found->row(0) - c.row(4)).norm(), 0.0, 1e-9);  // first marker = offset 0
  EXPECT_NEAR((found->row(4) - c.row(0)).norm(), 0.0, 1e-9);
}

TEST(DetectWand, RejectsWrongSpacingAndThreeMarkerAmbiguity) {
  WandModel wand{{0.0, 60.0, 200.0, 300.0, 500.0}};
  PointsX2 c(5, 2);
  for (int k = 0; k < 5; ++k) c.row(k) << 50 + 60.0 * k, 200;  // equal spacing: not this wand
  EXPECT_FALSE(DetectWand(c, wand, WandDetectionOptions()).has_value());
  WandModel three{{0.0, 180.0, 500.0}};
  PointsX2 t(3, 2);
  t << 10, 10, 10 + 0.36 * 300, 10, 310, 10;
  const auto found = DetectWand(t, three, WandDetectionOptions());
  ASSERT_TRUE(found.has_value());
  EXPECT_DOUBLE_EQ((*found)(1, 0), 10 + 0.36 * 300);
}

TEST(WandCalibration, RecoversFourCamerasOnASmallScene) {
  const WandScene s = MakeWandScene(4, 400, 0.1, 11);
  const WandCalibrationSummary r = CalibrateScene(s);
  ASSERT_EQ(r.status, CalibStatus::kSuccess) << r.message;
  for (size_t c = 0; c < s.truth.size(); ++c) {
    const FixedCamera& t = s.truth[c];
    const FixedCamera& e = r.cameras[c];
    // 0.1 px noise over 4-8 m baselines: a few mm, a few hundredths of a degree.
    EXPECT_LT((e.Center() - t.Center()).norm(), 6.0) << t.id;
    EXPECT_LT(AngleDeg(e.cam_from_world.R, t.cam_from_world.R), 0.15) << t.id;
    EXPECT_NEAR(e.intrinsics.alpha, t.intrinsics.alpha, 1.5) << t.id;
    EXPECT_NEAR(e.intrinsics.k1, t.intrinsics.k1, 0.01) << t.id;
    EXPECT_LT(r.quality[c].rms_px, 0.12) << t.id;  // noise 0.1 px per coordinate
    EXPECT_FALSE(r.quality[c].suspect) << r.quality[c].why_suspect;
  }
  EXPECT_LT(r.length_error_mean_mm, 0.8);
  EXPECT_LT(std::abs(r.length_error_mm.mean()), 0.1);  // unbiased: the wand sets the scale
  EXPECT_GT(r.iterations, 1);
}

TEST(WandCalibration, ExactWithoutNoise) {
  const WandScene s = MakeWandScene(3, 200, 0.0, 17);
  const WandCalibrationSummary r = CalibrateWand(s.initial, s.wand, s.sightings, WandCalibrationOptions());
  ASSERT_EQ(r.status, CalibStatus::kSuccess) << r.message;
  const int ref = r.reference_camera;
  for (size_t c = 0; c < s.truth.size(); ++c) {
    const Rigidd t = s.truth[c].cam_from_world * s.truth[ref].cam_from_world.Inverse();
    const Rigidd e = r.cameras[c].cam_from_world * r.cameras[ref].cam_from_world.Inverse();
    EXPECT_LT((t.t - e.t).norm(), 1e-3) << c;
    EXPECT_NEAR(r.cameras[c].intrinsics.k2, s.truth[c].intrinsics.k2, 1e-6) << c;
  }
  EXPECT_LT(r.rms_px, 1e-6);
}

TEST(WandCalibration, NamesACameraWithTooFewSightings) {
  WandScene s = MakeWandScene(3, 200, 0.1, 3);
  std::vector<WandSighting> kept;
  int n2 = 0;
  for (const WandSighting& w : s.sightings) {
    if (w.camera != 2 || n2++ < 10) kept.push_back(w);
  }
  const WandCalibrationSummary r = CalibrateWand(s.initial, s.wand, kept, WandCalibrationOptions());
  EXPECT_EQ(r.status, CalibStatus::kTooFewObservations);
  EXPECT_NE(r.message.find("cam2"), std::string::npos) << r.message;
}

TEST(WandCalibration, MalformedInputIsNamed) {
  WandScene s = MakeWandScene(3, 100, 0.1, 5);
  WandCalibrationOptions o;
  {
    WandModel bad{{0.0, 250.0, 500.0}};  // symmetric: ends cannot be told apart
    const auto r = CalibrateWand(s.initial, bad, s.sightings, o);
    EXPECT_EQ(r.status, CalibStatus::kInvalidInput);
    EXPECT_NE(r.message.find("middle marker"), std::string::npos) << r.message;
  }
  {
    auto sg = s.sightings;
    sg[7].camera = 9;
    const auto r = CalibrateWand(s.initial, s.wand, sg, o);
    EXPECT_EQ(r.status, CalibStatus::kInvalidInput);
    EXPECT_NE(r.message.find("sighting 7"), std::string::npos) << r.message;
  }
  {
    auto sg = s.sightings;
    sg[3].pixels(2, 1) = NAN;
    const auto r = CalibrateWand(s.initial, s.wand, sg, o);
    EXPECT_NE(r.message.find("non-finite"), std::string::npos) << r.message;
  }
  {
    auto sg = s.sightings;
    sg[4].pixels.conservativeResize(3, 2);
    const auto r = CalibrateWand(s.initial, s.wand, sg, o);
    EXPECT_NE(r.message.find("the wand has 5"), std::string::npos) << r.message;
  }
}

TEST(WandCalibration, WrongWandSpacingFailsInsteadOfFitting) {
  WandScene s = MakeWandScene(3, 300, 0.1, 8);
  WandModel wrong{{0.0, 110.0, 240.0, 320.0, 500.0}};  // user typed the wrong inner offsets
  const auto r = CalibrateWand(s.initial, wrong, s.sightings, WandCalibrationOptions());
  EXPECT_EQ(r.status, CalibStatus::kTooManyOutliers) << r.message;
}

TEST(FloorFrame, AlignsInAnyOrderAndRejectsAWrongFrame) {
  PointsX3 model(4, 3);
  model << 0, 0, 0, 300, 0, 0, 600, 0, 0, 0, 400, 0;
  Rigidd calib_from_world;
  const Eigen::Vector3d aa(0.3, -0.2, 1.1);
  calib_from_world.R = RotationFromAngleAxis(aa.data());
  calib_from_world.t = Eigen::Vector3d(100, -50, 2000);
  PointsX3 meas(4, 3);
  const int order[4] = {2, 0, 3, 1};
  for (int i = 0; i < 4; ++i) meas.row(order[i]) = (calib_from_world * model.row(i).transpose()).transpose();
  const FloorAlignment a = AlignFloorFrame(model, meas);
  ASSERT_TRUE(a.ok) << a.message;
  EXPECT_EQ(a.assignment, std::vector<int>({2, 0, 3, 1}));
  EXPECT_LT((a.world_from_calib.R * calib_from_world.R - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  PointsX3 scaled = 1.3 * meas;
  EXPECT_FALSE(AlignFloorFrame(model, scaled).ok);
}

TEST(BumpCheck, NamesTheMovedCameraAndNotTheOthers) {
  const WandScene s = MakeWandScene(5, 300, 0.1, 21);
  // Saved calibration = truth; then camera 3 turns by 0.1 deg and camera 1 shifts 2 mm sideways.
  std::vector<FixedCamera> now = s.truth;
  const Eigen::Vector3d turn(0.0, 0.1 * M_PI / 180.0, 0.0);
  Rigidd r;
  r.R = RotationFromAngleAxis(turn.data());
  now[3].cam_from_world = r * now[3].cam_from_world;
  now[1].cam_from_world.t += Eigen::Vector3d(2.0, 0.0, 0.0);
  const auto wave = SimulateWave(now, s.wand, 150, 0.1, 99);
  const BumpSummary b = CheckBump(s.truth, s.wand, wave, BumpOptions());
  ASSERT_EQ(b.status, CalibStatus::kSuccess) << b.message;
  EXPECT_EQ(b.moved, std::vector<std::string>({"cam1", "cam3"}));
  EXPECT_NEAR(b.cameras[3].rotation_deg, 0.1, 0.03);
  for (int c : {0, 2, 4}) EXPECT_LT(b.cameras[c].displacement_px, 0.1) << c;
  // Nothing moved: nothing named.
  const auto still = SimulateWave(s.truth, s.wand, 150, 0.1, 98);
  const BumpSummary n = CheckBump(s.truth, s.wand, still, BumpOptions());
  ASSERT_EQ(n.status, CalibStatus::kSuccess) << n.message;
  EXPECT_TRUE(n.moved.empty()) << n.message;
}

// Four ceiling heads (truth = nominal + mm / tenth-of-a-degree errors) aimed near the wand with
// jitter, noise-free projections: the heads and intrinsics come back exactly (relative to the
// reference camera, whose base fixes the world).
TEST(WandCalibrationPanTilt, ExactWithoutNoise) {
  std::vector<Camera> nominal, truth;
  for (int c = 0; c < 4; ++c) {
    const double a = M_PI / 2 * c + 0.3;
    const Camera n("cam" + std::to_string(c), Intrinsics(),
                   PanTiltHead::CeilingMounted(Eigen::Vector3d(3300 * std::cos(a), 3300 * std::sin(a), 3000),
                                               a + M_PI));
    nominal.push_back(n);
    Camera t = PerturbCamera(n, CameraPerturbation(), 40 + c);
    Intrinsics in = t.intrinsics();
    in.k1 = -0.1;
    in.k2 = 0.02;
    truth.push_back(Camera(t.id(), in, t.head()));
  }
  WandModel wand{{0.0, 60.0, 200.0, 300.0, 500.0}};
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-700, 700);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::vector<WandSighting> sightings;
  for (int f = 0; f < 250; ++f) {
    const Eigen::Vector3d mid(u(rng), u(rng), 1000 + 0.7 * u(rng));
    const Eigen::Vector3d d = Eigen::Vector3d(n01(rng), n01(rng), n01(rng)).normalized();
    for (int c = 0; c < 4; ++c) {
      const AimResult aim = AimAt(nominal[c].head(), mid, 0.0, 0.5);
      if (!aim.ok) continue;
      WandSighting s;
      s.frame = f;
      s.camera = c;
      s.pan_rad = aim.pan + 0.03 * n01(rng);
      s.tilt_rad = aim.tilt + 0.03 * n01(rng);
      const Rigidd cam_from_world = truth[c].head().CamFromWorld(s.pan_rad, s.tilt_rad);
      s.pixels.resize(5, 2);
      bool ok = true;
      for (int k = 0; k < 5 && ok; ++k) {
        Eigen::Vector2d px;
        ok = Project(truth[c].intrinsics(), cam_from_world * (mid + (wand.offsets_mm[k] - 250) * d), &px) &&
             truth[c].intrinsics().InImage(px);
        s.pixels.row(k) = px.transpose();
      }
      if (ok) sightings.push_back(s);
    }
  }
  const PanTiltWandSummary r = CalibrateWandPanTilt(nominal, wand, sightings, WandCalibrationOptions());
  ASSERT_EQ(r.status, CalibStatus::kSuccess) << r.message;
  EXPECT_LT(r.rms_px, 1e-5);
  const int ref = r.reference_camera;
  for (int c = 0; c < 4; ++c) {
    EXPECT_NEAR(r.cameras[c].intrinsics().k1, -0.1, 1e-5) << c;
    for (double pan : {-0.2, 0.2}) {
      // cam_c at (pan, 0.5) relative to the reference camera at (0, 0.5).
      const Rigidd t = truth[c].head().CamFromWorld(pan, 0.5) * truth[ref].head().CamFromWorld(0, 0.5).Inverse();
      const Rigidd e = r.cameras[c].head().CamFromWorld(pan, 0.5) *
                       r.cameras[ref].head().CamFromWorld(0, 0.5).Inverse();
      EXPECT_LT((t.t - e.t).norm(), 1e-3) << c;
      EXPECT_LT(AngleDeg(t.R, e.R), 1e-5) << c;
    }
  }
  // A non-finite encoder angle is named.
  std::vector<WandSighting> bad = sightings;
  bad[5].tilt_rad = NAN;
  const PanTiltWandSummary b = CalibrateWandPanTilt(nominal, wand, bad, WandCalibrationOptions());
  EXPECT_EQ(b.status, CalibStatus::kInvalidInput);
  EXPECT_NE(b.message.find("sighting 5"), std::string::npos) << b.message;
}

}  // namespace
}  // namespace ptm

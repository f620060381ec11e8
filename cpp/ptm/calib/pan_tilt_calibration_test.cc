#include "ptm/calib/pan_tilt_calibration.h"

#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "ptm/calib/sweep_simulator.h"

namespace ptm {
namespace {

// A ceiling camera 2.8 m up looking towards a 2 m x 2 m x 1.5 m frame 2.5 m away.
Camera NominalCamera(const std::string& id = "cam0", double x = 0.0, double y = 0.0,
                     double yaw = 0.0) {
  Intrinsics in;  // 512 x 512, alpha 560, no distortion
  return Camera(id, in, PanTiltHead::CeilingMounted(Eigen::Vector3d(x, y, 2800.0), yaw));
}

CalibrationFrame Frame(uint64_t seed = 7) {
  return MakeBoxFrame(20, Eigen::Vector3d(1800, -900, 0), Eigen::Vector3d(3400, 900, 1500), seed);
}

struct Scenario {
  Camera nominal = NominalCamera();
  Camera truth;
  CalibrationFrame frame = Frame();
  std::vector<PanTiltObservation> obs;
};

Scenario MakeScenario(uint64_t seed, const SweepOptions& sweep = SweepOptions()) {
  Scenario s;
  s.truth = PerturbCamera(s.nominal, CameraPerturbation(), seed);
  s.obs = SimulateSweep(s.nominal, s.truth, s.frame, sweep, seed + 100);
  return s;
}

// The accuracy scenario: a planned sweep over +-0.7 FOV with 100 orientations of a 40-marker frame
// spread over 3 m x 3 m x 1.5 m (the 50 x 20 benchmark sweep reaches ~1-4 mm at 4 m, see
// docs/calibration.md).
Scenario MakeWideScenario(uint64_t seed, double mis_association_fraction = 0.0) {
  Scenario s;
  s.frame = MakeBoxFrame(40, Eigen::Vector3d(1100, -1500, 0), Eigen::Vector3d(4100, 1500, 1500), 7);
  SweepOptions sweep;
  sweep.num_orientations = 150;
  sweep.offset_fraction_of_fov = 0.7;
  sweep.mis_association_fraction = mis_association_fraction;
  s.truth = PerturbCamera(s.nominal, CameraPerturbation(), seed);
  s.obs = SimulateSweep(s.nominal, s.truth, s.frame, sweep, seed + 100);
  return s;
}

std::vector<double> TrueParams(const Camera& truth) {
  std::vector<double> p;
  for (double v : truth.intrinsics().ToParams()) p.push_back(v);
  for (double v : CanonicalHeadParams(truth.head().ToParams().data())) p.push_back(v);
  return p;
}

double MaxPointingErrorMm(const Camera& est, const Camera& truth) {
  double worst = 0;
  // Orientations across the swept range (the frame centroid is at pan ~0, tilt ~0.7).
  for (double pan : {-0.4, 0.0, 0.4})
    for (double tilt : {0.3, 0.7, 1.0}) worst = std::max(worst, PointingErrorMm(est, truth, pan, tilt));
  return worst;
}

TEST(CanonicalHead, KeepsCamFromWorldForEveryJointAngle) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, 1);
  for (int trial = 0; trial < 20; ++trial) {
    PanTiltHead h = PanTiltHead::CeilingMounted(Eigen::Vector3d(n(rng), n(rng), 3000), n(rng));
    auto p = h.ToParams();
    for (double& v : p) v += 0.05 * n(rng);
    h.SetParams(p.data());
    const PanTiltHead c = CanonicalHead(h);
    const auto cp = c.ToParams();
    for (int i : HeadGaugeFixedIndices()) EXPECT_EQ(cp[i], 0.0);
    for (double pan : {-1.0, 0.2, 2.0})
      for (double tilt : {-0.3, 0.5}) {
        const Rigidd a = h.CamFromWorld(pan, tilt), b = c.CamFromWorld(pan, tilt);
        EXPECT_LT((a.R - b.R).norm(), 1e-12);
        EXPECT_LT((a.t - b.t).norm(), 1e-9);
      }
  }
}

TEST(CalibratePanTilt, RecoversTrueParametersWithinThreeSigma) {
  for (uint64_t seed : {1, 2, 3}) {
    const Scenario sc = MakeScenario(seed);
    const auto s = CalibratePanTilt(sc.nominal, sc.frame, sc.obs, PanTiltCalibrationOptions());
    std::string why;
    ASSERT_TRUE(s.IsValid(&why)) << why;
    const std::vector<double> truth = TrueParams(sc.truth);
    int num_free = 0;
    for (int i = 0; i < kNumCameraParams; ++i) {
      const ParameterEstimate& p = s.parameters[i];
      if (p.fixed) {
        EXPECT_EQ(p.value, truth[i]) << p.name;  // gauge entries are 0 on both sides
        continue;
      }
      ++num_free;
      ASSERT_TRUE(std::isfinite(p.sigma) && p.sigma > 0) << p.name;
      EXPECT_LT(std::abs(p.value - truth[i]), 3.0 * p.sigma)
          << "seed " << seed << " " << p.name << " = " << p.value << " +- " << p.sigma
          << ", truth " << truth[i];
    }
    EXPECT_EQ(num_free, 21);
    // The estimate is far better than the start: sigmas are far below the perturbation.
    EXPECT_GT(s.initial_rms_px, 10 * s.rms_px);
  }
}

TEST(CalibratePanTilt, ReachesNoiseFloorAndPointsWithinHalfMillimetreAtFourMetres) {
  double sum_pointing_mm = 0;
  const std::vector<uint64_t> seeds = {11, 21, 31};
  for (uint64_t seed : seeds) {
    const Scenario sc = MakeWideScenario(seed);
    const auto s = CalibratePanTilt(sc.nominal, sc.frame, sc.obs, PanTiltCalibrationOptions());
    ASSERT_TRUE(s.IsValid());
    ASSERT_GE(s.num_observations, 2000);
    // Expected per-coordinate RMS of a least-squares fit: sigma sqrt(1 - p / (2 n)).
    const double floor_px = 0.1 * std::sqrt(1.0 - 21.0 / (2.0 * s.num_observations));
    EXPECT_LT(std::abs(s.rms_px / floor_px - 1.0), 0.05) << s.rms_px << " vs " << floor_px;
    EXPECT_NEAR(s.sigma0_px, 0.1, 0.01);
    const double pointing_mm = MaxPointingErrorMm(s.ToCamera(), sc.truth);
    std::printf("seed %d: rms %.4f px (floor %.4f), worst pointing error at 4 m %.3f mm "
                "(nominal %.3f mm)\n", static_cast<int>(seed), s.rms_px, floor_px, pointing_mm,
                MaxPointingErrorMm(sc.nominal, sc.truth));
    EXPECT_LT(pointing_mm, 0.75);
    sum_pointing_mm += pointing_mm;
    EXPECT_GT(MaxPointingErrorMm(sc.nominal, sc.truth), 5.0);  // the nominal is far off
    EXPECT_EQ(s.cost_per_iteration.size(), s.rms_per_iteration_px.size());
    EXPECT_GT(s.first_fine_iteration, 0);
    EXPECT_LT(s.rms_per_iteration_px.back(), s.rms_per_iteration_px.front());
  }
  EXPECT_LT(sum_pointing_mm / seeds.size(), 0.5);
}

TEST(CalibratePanTilt, SharedOrientationPosesGiveTheSameSolution) {
  const Scenario sc = MakeScenario(8);
  PanTiltCalibrationOptions shared, plain;
  shared.share_orientation_poses = true;
  plain.share_orientation_poses = false;
  const auto a = CalibratePanTilt(sc.nominal, sc.frame, sc.obs, shared);
  const auto b = CalibratePanTilt(sc.nominal, sc.frame, sc.obs, plain);
  ASSERT_TRUE(a.IsValid());
  ASSERT_TRUE(b.IsValid());
  EXPECT_EQ(a.iterations, b.iterations);
  for (int i = 0; i < kNumCameraParams; ++i) {
    EXPECT_NEAR(a.parameters[i].value, b.parameters[i].value,
                1e-6 * std::max(1.0, std::abs(b.parameters[i].value)))
        << a.parameters[i].name;
    EXPECT_NEAR(a.parameters[i].sigma, b.parameters[i].sigma, 1e-6 * b.parameters[i].sigma + 1e-15)
        << a.parameters[i].name;
  }
}

TEST(CalibratePanTilt, AllAtOnceBeatsSequential) {
  const Scenario sc = MakeScenario(5);
  const auto all = CalibratePanTilt(sc.nominal, sc.frame, sc.obs, PanTiltCalibrationOptions());
  const auto seq =
      CalibratePanTiltSequential(sc.nominal, sc.frame, sc.obs, PanTiltCalibrationOptions());
  ASSERT_TRUE(all.IsValid());
  EXPECT_LT(all.rms_px, seq.rms_px);
  EXPECT_LT(MaxPointingErrorMm(all.ToCamera(), sc.truth),
            MaxPointingErrorMm(seq.ToCamera(), sc.truth));
}

TEST(CalibratePanTilt, FivePercentMisassociationsStayWithinTenPercentOfClean) {
  const Scenario clean = MakeWideScenario(12);
  const Scenario dirty = MakeWideScenario(12, 0.05);  // same truth, orientations and noise
  ASSERT_EQ(clean.obs.size(), dirty.obs.size());
  // The clean reference without the observations whose ids were corrupted: what a perfect
  // outlier rejection can reach (the corrupted observations carry no information).
  Scenario subset = clean;
  subset.obs.clear();
  int num_bad = 0;
  for (size_t i = 0; i < clean.obs.size(); ++i) {
    if (clean.obs[i].marker_id == dirty.obs[i].marker_id) subset.obs.push_back(clean.obs[i]);
    else ++num_bad;
  }
  ASSERT_GT(num_bad, 0.03 * clean.obs.size());
  const PanTiltCalibrationOptions o;
  const auto c = CalibratePanTilt(clean.nominal, clean.frame, clean.obs, o);
  const auto r = CalibratePanTilt(subset.nominal, subset.frame, subset.obs, o);
  const auto d = CalibratePanTilt(dirty.nominal, dirty.frame, dirty.obs, o);
  ASSERT_TRUE(c.IsValid());
  ASSERT_TRUE(r.IsValid());
  std::string why;
  ASSERT_TRUE(d.IsValid(&why)) << why;
  EXPECT_EQ(d.num_observations - d.num_inliers, num_bad);  // exactly the wrong ids are flagged
  EXPECT_LT(std::abs(d.rms_px / c.rms_px - 1.0), 0.10);
  const double ec = MaxPointingErrorMm(c.ToCamera(), clean.truth);
  const double er = MaxPointingErrorMm(r.ToCamera(), clean.truth);
  const double ed = MaxPointingErrorMm(d.ToCamera(), dirty.truth);
  std::printf("pointing error at 4 m: clean %.3f mm, clean minus corrupted %.3f mm, "
              "5%% mis-associated %.3f mm\n", ec, er, ed);
  EXPECT_LT(ed, 0.5);
  // The corrupted rows move no parameter by more than 10% of its sigma relative to the reference
  // without them (so every derived error stays within 10% of the clean result's error bars).
  for (int i = 0; i < kNumCameraParams; ++i) {
    if (r.parameters[i].fixed) continue;
    EXPECT_LT(std::abs(d.parameters[i].value - r.parameters[i].value), 0.1 * r.parameters[i].sigma)
        << r.parameters[i].name;
    EXPECT_LT(std::abs(d.parameters[i].sigma / r.parameters[i].sigma - 1.0), 0.1)
        << r.parameters[i].name;
  }
  // Without the robust loss the same data is far worse: the test can fail.
  PanTiltCalibrationOptions plain;
  plain.robust_loss = RobustLoss::kNone;
  plain.max_outlier_fraction = 0.99;
  plain.max_num_iterations = 20;
  const auto p = CalibratePanTilt(dirty.nominal, dirty.frame, dirty.obs, plain);
  EXPECT_GT(MaxPointingErrorMm(p.ToCamera(), dirty.truth), 2.0 * ed);
}

TEST(CalibratePanTilt, RejectsTooFewObservations) {
  Scenario sc = MakeScenario(2);
  sc.obs.resize(20);
  const auto s = CalibratePanTilt(sc.nominal, sc.frame, sc.obs, PanTiltCalibrationOptions());
  EXPECT_EQ(s.status, CalibStatus::kTooFewObservations);
  EXPECT_NE(s.message.find("20 observations"), std::string::npos) << s.message;
  EXPECT_FALSE(s.IsValid());
}

TEST(CalibratePanTilt, RejectsSweepMovingOneAxisOnly) {
  SweepOptions pan_only;
  pan_only.pan_only = true;
  const Scenario a = MakeScenario(2, pan_only);
  const auto sa = CalibratePanTilt(a.nominal, a.frame, a.obs, PanTiltCalibrationOptions());
  EXPECT_EQ(sa.status, CalibStatus::kUnobservable);
  EXPECT_NE(sa.message.find("tilt joint"), std::string::npos) << sa.message;
  SweepOptions tilt_only;
  tilt_only.tilt_only = true;
  const Scenario b = MakeScenario(2, tilt_only);
  const auto sb = CalibratePanTilt(b.nominal, b.frame, b.obs, PanTiltCalibrationOptions());
  EXPECT_EQ(sb.status, CalibStatus::kUnobservable);
  EXPECT_NE(sb.message.find("pan joint"), std::string::npos) << sb.message;
}

TEST(CalibratePanTilt, OneAxisSweepWithoutSpanCheckIsCaughtByTheJacobian) {
  SweepOptions pan_only;
  pan_only.pan_only = true;
  const Scenario a = MakeScenario(4, pan_only);
  PanTiltCalibrationOptions o;
  o.min_joint_span_rad = 0.0;  // let it through to the solver
  const auto s = CalibratePanTilt(a.nominal, a.frame, a.obs, o);
  EXPECT_EQ(s.status, CalibStatus::kUnobservable) << s.message;
  EXPECT_NE(s.message.find("head.tilt"), std::string::npos) << s.message;
}

TEST(CalibratePanTilt, RejectsUnknownMarkerId) {
  Scenario sc = MakeScenario(2);
  sc.obs[17].marker_id = 999;
  const auto s = CalibratePanTilt(sc.nominal, sc.frame, sc.obs, PanTiltCalibrationOptions());
  EXPECT_EQ(s.status, CalibStatus::kInvalidInput);
  EXPECT_NE(s.message.find("observation 17"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find("999"), std::string::npos) << s.message;
}

TEST(CalibratePanTilt, RejectsHeavyOutliers) {
  SweepOptions bad;
  bad.mis_association_fraction = 0.5;
  const Scenario sc = MakeScenario(2, bad);
  const auto s = CalibratePanTilt(sc.nominal, sc.frame, sc.obs, PanTiltCalibrationOptions());
  EXPECT_EQ(s.status, CalibStatus::kTooManyOutliers) << s.message;
  EXPECT_FALSE(s.IsValid());
}

TEST(CalibratePanTilt, SingleMarkerFrameIsUnobservable) {
  // A single marker seen at every orientation: the frame has no depth at all.
  Scenario sc = MakeScenario(2);
  CalibrationFrame single;
  single.marker_ids = {0};
  single.points_in_world = sc.frame.points_in_world.topRows(1);
  PanTiltCalibrationOptions o;
  o.min_markers = 1;
  std::vector<PanTiltObservation> obs;
  SweepOptions sw;
  sw.num_orientations = 200;
  obs = SimulateSweep(sc.nominal, sc.truth, single, sw, 5);
  const auto s = CalibratePanTilt(sc.nominal, single, obs, o);
  EXPECT_EQ(s.status, CalibStatus::kUnobservable) << s.message;
  EXPECT_FALSE(s.unobservable.empty());
}

TEST(CalibratePanTilt, RejectsPointsBehindTheInitialCamera) {
  Scenario sc = MakeScenario(2);
  Camera flipped("cam0", sc.nominal.intrinsics(),
                 PanTiltHead::CeilingMounted(Eigen::Vector3d(0, 0, 2800), M_PI));
  const auto s = CalibratePanTilt(flipped, sc.frame, sc.obs, PanTiltCalibrationOptions());
  EXPECT_EQ(s.status, CalibStatus::kInvalidInput);
  EXPECT_NE(s.message.find("behind the initial camera"), std::string::npos) << s.message;
}

TEST(CalibratePanTilt, OptionsCheckNamesTheField) {
  PanTiltCalibrationOptions o;
  o.loss_scale_px = -1;
  std::string why;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("loss_scale_px"), std::string::npos);
  Scenario sc = MakeScenario(2);
  const auto s = CalibratePanTilt(sc.nominal, sc.frame, sc.obs, o);
  EXPECT_EQ(s.status, CalibStatus::kInvalidInput);
}

TEST(CalibrateJoint, RefinesRoughFrameAndCameras) {
  // Three cameras around the frame; the frame's coordinates are known to +-3 mm only.
  const CalibrationFrame truth_frame = Frame(9);
  CalibrationFrame rough = truth_frame;
  std::mt19937_64 rng(4);
  std::normal_distribution<double> n(0, 3.0);
  for (int m = 0; m < rough.num_markers(); ++m)
    for (int k = 0; k < 3; ++k) rough.points_in_world(m, k) += n(rng);
  const std::vector<Camera> nominal = {NominalCamera("a", 0, 0, 0),
                                       NominalCamera("b", 2600, -3000, M_PI / 2),
                                       NominalCamera("c", 5200, 0, M_PI)};
  std::vector<Camera> truth, single;
  std::vector<std::vector<PanTiltObservation>> obs;
  for (size_t c = 0; c < nominal.size(); ++c) {
    truth.push_back(PerturbCamera(nominal[c], CameraPerturbation(), 30 + c));
    obs.push_back(SimulateSweep(nominal[c], truth[c], truth_frame, SweepOptions(), 40 + c));
    const auto s = CalibratePanTilt(nominal[c], rough, obs[c], PanTiltCalibrationOptions());
    ASSERT_TRUE(s.IsValid()) << s.message;
    single.push_back(s.ToCamera());
  }
  JointCalibrationOptions jo;
  jo.marker_prior_sigma_mm = 3.0;
  const auto j = CalibrateJoint(single, rough, obs, jo);
  std::string why;
  ASSERT_TRUE(j.IsValid(&why)) << why;
  double before = 0, after = 0;
  for (int m = 0; m < truth_frame.num_markers(); ++m) {
    before += (rough.points_in_world.row(m) - truth_frame.points_in_world.row(m)).squaredNorm();
    after += (j.refined_frame.points_in_world.row(m) - truth_frame.points_in_world.row(m))
                 .squaredNorm();
  }
  EXPECT_LT(after, 0.5 * before);
  double single_err = 0, joint_err = 0;
  for (size_t c = 0; c < nominal.size(); ++c) {
    single_err += MaxPointingErrorMm(single[c], truth[c]);
    joint_err += MaxPointingErrorMm(j.cameras[c].ToCamera(), truth[c]);
  }
  EXPECT_LT(joint_err, single_err);
}

TEST(CalibrateJoint, RejectsMismatchedInput) {
  const auto j = CalibrateJoint({NominalCamera()}, Frame(), {}, JointCalibrationOptions());
  EXPECT_EQ(j.status, CalibStatus::kInvalidInput);
  EXPECT_FALSE(j.IsValid());
}

}  // namespace
}  // namespace ptm

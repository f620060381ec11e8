// The two wand calibrations (fixed cameras, pan-tilt heads) put together from the steps in
// wand_detection.cc, wand_initial_poses.cc, wand_adjustment.cc and wand_floor_frame.cc; what is
// theirs alone is the camera block with its gauge and the cost functor.
#include "ptm/calib/wand_calibration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <set>
#include <string>

#include <ceres/ceres.h>

#include "ptm/calib/wand_calibration_internal.h"

namespace ptm {

namespace wand_detail {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(pos));
  const size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (pos - static_cast<double>(i)) * (v[j] - v[i]);
}

bool Normalize(const Intrinsics& intr, const Eigen::Vector2d& px, Eigen::Vector2d* xy) {
  double x, y;
  if (!UndistortNormalized(intr, (px.x() - intr.cx) / intr.alpha, (px.y() - intr.cy) / intr.alpha,
                           &x, &y)) {
    return false;
  }
  *xy = Eigen::Vector2d(x, y);
  return true;
}

Eigen::Vector2d ProjectPx(const FixedCamera& cam, const Eigen::Vector3d& X) {
  Eigen::Vector2d px(NAN, NAN);
  Project(cam.intrinsics, cam.cam_from_world * X, &px);
  return px;
}

std::array<double, 6> PoseParams(const Rigidd& cam_from_world) {
  const Eigen::Vector3d aa = AngleAxisFromRotation(cam_from_world.R);
  return {aa.x(), aa.y(), aa.z(), cam_from_world.t.x(), cam_from_world.t.y(), cam_from_world.t.z()};
}

std::string CheckSightings(int num_cameras, const WandModel& wand,
                           const std::vector<WandSighting>& sightings) {
  std::set<std::pair<int, int>> seen;
  for (size_t i = 0; i < sightings.size(); ++i) {
    const WandSighting& s = sightings[i];
    const std::string where = "sighting " + std::to_string(i) + " (frame " +
                              std::to_string(s.frame) + ", camera " + std::to_string(s.camera) +
                              "): ";
    if (s.camera < 0 || s.camera >= num_cameras) {
      return where + "camera index out of range (" + std::to_string(num_cameras) + " cameras)";
    }
    if (s.pixels.rows() != wand.num_markers()) {
      return where + std::to_string(s.pixels.rows()) + " markers, the wand has " +
             std::to_string(wand.num_markers());
    }
    if (!s.pixels.allFinite()) return where + "non-finite pixel";
    if (!seen.insert({s.frame, s.camera}).second) return where + "duplicate (frame, camera)";
  }
  return "";
}

std::string WhyInvalid(const FixedCamera& camera) {
  std::string why;
  return camera.intrinsics.IsValid(&why) ? "" : "camera " + camera.id + ": " + why;
}

std::string WhyInvalid(const Camera& camera) {
  std::string why;
  return camera.intrinsics().IsValid(&why) && camera.head().IsValid(&why)
             ? ""
             : "camera " + camera.id() + ": " + why;
}

SightingIndex::SightingIndex(int num_cameras, const std::vector<WandSighting>& sightings)
    : of_camera(num_cameras) {
  for (size_t i = 0; i < sightings.size(); ++i) {
    of_camera[sightings[i].camera].push_back(static_cast<int>(i));
    of_frame[sightings[i].frame].push_back(static_cast<int>(i));
  }
}

std::string CheckSightingCounts(const std::vector<std::string>& ids,
                                const std::vector<std::vector<int>>& of_camera, int min_sightings,
                                const std::string& hint) {
  for (size_t c = 0; c < ids.size(); ++c) {
    if (static_cast<int>(of_camera[c].size()) < min_sightings) {
      return "camera " + ids[c] + " saw the wand in " + std::to_string(of_camera[c].size()) +
             " frames, at least " + std::to_string(min_sightings) + " are needed" + hint;
    }
  }
  return "";
}

}  // namespace wand_detail

using namespace wand_detail;  // NOLINT: the steps of the calibration

namespace {

// Reprojection residual (px) of wand marker k at p + s_k d in a camera (intrinsics, pose); the
// wand block is [p (3), d (3)], d on the unit sphere.
struct WandCost {
  WandCost(double s, const Eigen::Vector2d& px) : s_(s), observed_(px) {}

  template <typename T>
  bool operator()(const T* intr, const T* pose, const T* wand, T* residual) const {
    const T* p = wand;
    const T* d = wand + 3;
    const Vec3<T> X(p[0] + T(s_) * d[0], p[1] + T(s_) * d[1], p[2] + T(s_) * d[2]);
    const Vec3<T> Xc = Rigid<T>::FromParams(pose) * X;
    T pixel[2];
    if (!ProjectCamPoint(intr, Xc.data(), pixel)) return false;
    residual[0] = pixel[0] - T(observed_.x());
    residual[1] = pixel[1] - T(observed_.y());
    return true;
  }

  double s_;
  Eigen::Vector2d observed_;
};

// Residuals (px) of all K markers of one sighting by a pan-tilt camera at its encoder angles;
// the head chain is computed once per sighting.
template <int K>
struct PanTiltWandCost {
  PanTiltWandCost(const std::vector<double>& s, const PointsX2& px, double pan, double tilt)
      : pan_(pan), tilt_(tilt) {
    for (int k = 0; k < K; ++k) {
      s_[k] = s[k];
      obs_[k] = px.row(k).transpose();
    }
  }

  template <typename T>
  bool operator()(const T* intr, const T* head, const T* wand, T* residual) const {
    const Rigid<T> cam_from_world = CamFromWorld<T>(head, T(pan_), T(tilt_));
    for (int k = 0; k < K; ++k) {
      const Vec3<T> X(wand[0] + T(s_[k]) * wand[3], wand[1] + T(s_[k]) * wand[4],
                      wand[2] + T(s_[k]) * wand[5]);
      const Vec3<T> Xc = cam_from_world * X;
      T pixel[2];
      if (!ProjectCamPoint(intr, Xc.data(), pixel)) return false;
      residual[2 * k] = pixel[0] - T(obs_[k].x());
      residual[2 * k + 1] = pixel[1] - T(obs_[k].y());
    }
    return true;
  }

  double pan_, tilt_;
  double s_[K];
  Eigen::Vector2d obs_[K];
};

}  // namespace

// ---- Models and options ------------------------------------------------------------------------

bool WandCalibrationOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (min_sightings < 5) return fail("min_sightings must be >= 5, got " + std::to_string(min_sightings));
  if (min_shared_frames < 8) {
    return fail("min_shared_frames must be >= 8, got " + std::to_string(min_shared_frames));
  }
  if (!(coarse_loss_scale_px > 0) || !(loss_scale_px > 0) || !(outlier_threshold_px > 0)) {
    return fail("loss scales and outlier_threshold_px must be > 0");
  }
  if (!(max_outlier_fraction >= 0 && max_outlier_fraction <= 1)) {
    return fail("max_outlier_fraction must be in [0, 1]");
  }
  if (max_num_iterations < 1) return fail("max_num_iterations must be >= 1");
  if (num_threads < 1) return fail("num_threads must be >= 1");
  return true;
}

bool WandCalibrationSummary::IsValid(std::string* why) const {
  if (status != CalibStatus::kSuccess) {
    if (why) *why = ToString(status) + ": " + message;
    return false;
  }
  for (const FixedCamera& c : cameras) {
    std::string w;
    if (!c.intrinsics.IsValid(&w) || !c.cam_from_world.R.allFinite() ||
        !c.cam_from_world.t.allFinite()) {
      if (why) *why = "camera " + c.id + ": " + (w.empty() ? "non-finite pose" : w);
      return false;
    }
  }
  return true;
}

Camera FixedCamera::ToCamera() const {
  PanTiltHead head;
  const Rigidd world_from_cam = cam_from_world.Inverse();
  head.base_rotation = AngleAxisFromRotation(world_from_cam.R);
  head.base_translation = world_from_cam.t;
  return Camera(id, intrinsics, head);
}

// ---- Fixed cameras -----------------------------------------------------------------------------

WandCalibrationSummary CalibrateWand(const std::vector<FixedCamera>& initial,
                                     const WandModel& wand,
                                     const std::vector<WandSighting>& sightings,
                                     const WandCalibrationOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  WandCalibrationSummary out;
  out.cameras = initial;
  const int C = static_cast<int>(initial.size());
  out.message = CheckCalibrationInput(wand, options, initial, sightings);
  if (!out.message.empty()) return out;
  const int K = wand.num_markers();
  std::vector<std::string> ids(C);
  for (int c = 0; c < C; ++c) ids[c] = initial[c].id;

  const SightingIndex index(C, sightings);
  out.message = CheckSightingCounts(ids, index.of_camera, options.min_sightings,
                                    " (wave through its view)");
  if (!out.message.empty()) {
    out.status = CalibStatus::kTooFewObservations;
    return out;
  }
  const CalibStatus placed =
      PlaceFixedCameras(initial, sightings, index.of_frame, wand, options.min_shared_frames,
                        &out.cameras, &out.reference_camera, &out.message);
  if (placed != CalibStatus::kSuccess) {
    out.status = placed;
    return out;
  }
  const ViewOfSighting view = [&](int i) { return out.cameras[sightings[i].camera]; };
  WandPoses poses = InitialWandPoses(index.of_frame, sightings, wand, view);
  const int F = poses.size();
  if (F < options.min_sightings) {
    out.status = CalibStatus::kTooFewObservations;
    out.message = "only " + std::to_string(F) + " wand frames seen by two or more cameras could be "
                  "triangulated, at least " + std::to_string(options.min_sightings) + " needed";
    return out;
  }
  out.init_time_s = Seconds(t0);

  // Bundle adjustment over the intrinsics and cam_from_world of every camera, one residual
  // block per marker; the reference camera's pose is held.
  std::vector<std::array<double, kI>> intr(C);
  std::vector<std::array<double, 6>> pose(C);
  WandProblem problem;
  for (int c = 0; c < C; ++c) {
    intr[c] = initial[c].intrinsics.ToParams();
    pose[c] = PoseParams(out.cameras[c].cam_from_world);
    problem.intrinsics.push_back(intr[c].data());
    problem.cameras.push_back(pose[c].data());
  }
  auto cost = [&](int i, int k) {
    return WandCost(wand.offsets_mm[k] - wand.offsets_mm[0],
                    sightings[i].pixels.row(k).transpose());
  };
  problem.add_residuals = [&](ceres::Problem* p, ceres::LossFunction* loss, int i, double* w) {
    const int c = sightings[i].camera;
    for (int k = 0; k < K; ++k) {
      p->AddResidualBlock(
          new ceres::AutoDiffCostFunction<WandCost, 2, kI, 6, 6>(new WandCost(cost(i, k))), loss,
          intr[c].data(), pose[c].data(), w);
    }
  };
  const int ref = out.reference_camera;
  problem.hold_gauge = [&](ceres::Problem* p, int c) {
    if (c == ref) p->SetParameterBlockConstant(pose[c].data());
  };
  problem.residual_norms = [&](int i, std::vector<double>* norms) {
    const int c = sightings[i].camera;
    const int f = poses.IndexOf(sightings[i].frame);
    for (int k = 0; k < K; ++k) {
      double r[2];
      if (!cost(i, k)(intr[c].data(), pose[c].data(), poses.params[f].data(), r)) {
        norms->push_back(INFINITY);
      } else {
        norms->push_back(std::hypot(r[0], r[1]));
      }
    }
  };
  const Adjustment adjustment =
      AdjustInTwoStages(problem, &poses, sightings, C, options, "wrong wand spacing?");
  CopyStages(adjustment, &out);
  if (adjustment.status != CalibStatus::kTooManyOutliers) {
    out.solve_time_s = Seconds(t0) - out.init_time_s;
  }
  if (adjustment.status != CalibStatus::kSuccess) {
    out.status = adjustment.status;
    out.message = adjustment.message;
    return out;
  }

  // Write back and grade.
  for (int c = 0; c < C; ++c) {
    out.cameras[c].intrinsics = Intrinsics::FromParams(intr[c].data(), initial[c].intrinsics.width,
                                                       initial[c].intrinsics.height);
    out.cameras[c].cam_from_world = Rigidd::FromParams(pose[c].data());
  }
  out.rms_px = GradeCameras(ids, index.of_camera, adjustment, problem, options.suspect_rms_factor,
                            options.min_sightings, &out.quality);
  CopyLengthGrade(GradeWandLength(poses, sightings, adjustment.inlier, wand, view), &out);
  out.wand_points.resize(F, 3);
  out.wand_directions.resize(F, 3);
  for (int f = 0; f < F; ++f) {
    const std::array<double, 6>& w = poses.params[f];
    out.wand_points.row(f) << w[0], w[1], w[2];
    out.wand_directions.row(f) << w[3], w[4], w[5];
  }
  out.num_frames = F;
  out.status = CalibStatus::kSuccess;
  out.message = "ok";
  return out;
}

// ---- Pan-tilt heads moving during the wave ---------------------------------------------------

PanTiltWandSummary CalibrateWandPanTilt(const std::vector<Camera>& initial, const WandModel& wand,
                                        const std::vector<WandSighting>& sightings,
                                        const WandCalibrationOptions& options) {
  constexpr int kH = PanTiltHead::kNumParams;
  const auto t0 = std::chrono::steady_clock::now();
  PanTiltWandSummary out;
  out.cameras = initial;
  const int C = static_cast<int>(initial.size());
  out.message = CheckCalibrationInput(wand, options, initial, sightings);
  if (!out.message.empty()) return out;
  for (size_t i = 0; i < sightings.size(); ++i) {
    if (!std::isfinite(sightings[i].pan_rad) || !std::isfinite(sightings[i].tilt_rad)) {
      out.message = "sighting " + std::to_string(i) + ": non-finite encoder angle";
      return out;
    }
  }
  const int K = wand.num_markers();
  std::vector<double> s(K);
  for (int k = 0; k < K; ++k) s[k] = wand.offsets_mm[k] - wand.offsets_mm[0];
  std::vector<std::string> ids(C);
  for (int c = 0; c < C; ++c) ids[c] = initial[c].id();

  const SightingIndex index(C, sightings);
  out.message = CheckSightingCounts(ids, index.of_camera, options.min_sightings, "");
  if (!out.message.empty()) {
    out.status = CalibStatus::kTooFewObservations;
    return out;
  }
  // The reference camera: the one with the most sightings.
  int ref = 0;
  for (int c = 0; c < C; ++c) {
    if (index.of_camera[c].size() > index.of_camera[ref].size()) ref = c;
  }
  out.reference_camera = ref;

  std::vector<std::array<double, kI>> intr(C);
  std::vector<std::array<double, kH>> head(C);
  WandProblem problem;
  for (int c = 0; c < C; ++c) {
    intr[c] = initial[c].intrinsics().ToParams();
    head[c] = CanonicalHeadParams(initial[c].head().ToParams().data());
    problem.intrinsics.push_back(intr[c].data());
    problem.cameras.push_back(head[c].data());
  }
  // The pose of a sighting's camera at its angles, as a FixedCamera (for triangulation).
  const ViewOfSighting view = [&](int i) {
    const WandSighting& w = sightings[i];
    FixedCamera f;
    f.intrinsics = Intrinsics::FromParams(intr[w.camera].data(), initial[w.camera].intrinsics().width,
                                          initial[w.camera].intrinsics().height);
    f.cam_from_world = CamFromWorld<double>(head[w.camera].data(), w.pan_rad, w.tilt_rad);
    return f;
  };

  // Initial wand poses from the initial heads.
  WandPoses poses = InitialWandPoses(index.of_frame, sightings, wand, view);
  const int F = poses.size();
  if (F < options.min_sightings) {
    out.status = CalibStatus::kTooFewObservations;
    out.message = "only " + std::to_string(F) + " wand frames seen by two or more cameras could be "
                  "triangulated with the initial heads, at least " +
                  std::to_string(options.min_sightings) + " needed";
    return out;
  }

  // Bundle adjustment over the intrinsics and head of every camera, one residual block per
  // sighting; the gauge entries of every head and the reference camera's base are held.
  auto make_cost = [&](int i) -> ceres::CostFunction* {
    const WandSighting& w = sightings[i];
    if (K == 3) {
      return new ceres::AutoDiffCostFunction<PanTiltWandCost<3>, 6, kI, kH, 6>(
          new PanTiltWandCost<3>(s, w.pixels, w.pan_rad, w.tilt_rad));
    }
    return new ceres::AutoDiffCostFunction<PanTiltWandCost<5>, 10, kI, kH, 6>(
        new PanTiltWandCost<5>(s, w.pixels, w.pan_rad, w.tilt_rad));
  };
  problem.add_residuals = [&](ceres::Problem* p, ceres::LossFunction* loss, int i, double* w) {
    const int c = sightings[i].camera;
    p->AddResidualBlock(make_cost(i), loss, intr[c].data(), head[c].data(), w);
  };
  problem.hold_gauge = [&](ceres::Problem* p, int c) {
    std::vector<int> fixed_head = HeadGaugeFixedIndices();
    if (c == ref) {
      for (int j = 0; j < 6; ++j) fixed_head.push_back(j);
    }
    p->SetManifold(head[c].data(), new ceres::SubsetManifold(kH, fixed_head));
  };
  problem.residual_norms = [&](int i, std::vector<double>* norms) {
    std::unique_ptr<ceres::CostFunction> cost(make_cost(i));
    const int c = sightings[i].camera;
    const double* params[3] = {intr[c].data(), head[c].data(),
                               poses.params[poses.IndexOf(sightings[i].frame)].data()};
    std::vector<double> r(2 * K);
    if (!cost->Evaluate(params, r.data(), nullptr)) {
      norms->insert(norms->end(), K, INFINITY);
      return;
    }
    for (int k = 0; k < K; ++k) norms->push_back(std::hypot(r[2 * k], r[2 * k + 1]));
  };
  const Adjustment adjustment = AdjustInTwoStages(
      problem, &poses, sightings, C, options,
      "wrong wand spacing, or the initial heads too far off?");
  CopyStages(adjustment, &out);
  if (adjustment.status != CalibStatus::kTooManyOutliers) out.solve_time_s = Seconds(t0);
  if (adjustment.status != CalibStatus::kSuccess) {
    out.status = adjustment.status;
    out.message = adjustment.message;
    return out;
  }

  for (int c = 0; c < C; ++c) {
    PanTiltHead h = initial[c].head();
    h.SetParams(head[c].data());
    out.cameras[c] = Camera(initial[c].id(),
                            Intrinsics::FromParams(intr[c].data(), initial[c].intrinsics().width,
                                                   initial[c].intrinsics().height),
                            h);
  }
  // The pan-tilt grade does not flag a camera for few kept sightings (min_kept 0).
  out.rms_px = GradeCameras(ids, index.of_camera, adjustment, problem, options.suspect_rms_factor,
                            0, &out.quality);
  CopyLengthGrade(GradeWandLength(poses, sightings, adjustment.inlier, wand, view), &out);
  out.num_frames = F;
  out.status = CalibStatus::kSuccess;
  out.message = "ok";
  return out;
}

}  // namespace ptm

// The bump check of the wand calibration: a short new wave against a saved calibration, each
// camera re-sected from the wand markers triangulated by the others (wand_calibration.h).
#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>
#include <ceres/ceres.h>

#include "ptm/calib/wand_calibration_internal.h"

namespace ptm {

using wand_detail::CheckSightings;
using wand_detail::kI;
using wand_detail::PoseParams;
using wand_detail::ProjectPx;
using wand_detail::SightingIndex;

namespace {

// Reprojection residual (px) of a known world point under a pose with the intrinsics held.
struct ResectionCost {
  ResectionCost(const Intrinsics& intr, const Eigen::Vector3d& X, const Eigen::Vector2d& px)
      : intr_(intr.ToParams()), X_(X), observed_(px) {}

  template <typename T>
  bool operator()(const T* pose, T* residual) const {
    const Vec3<T> Xc = Rigid<T>::FromParams(pose) * X_.cast<T>();
    T intr[kI];
    for (int i = 0; i < kI; ++i) intr[i] = T(intr_[i]);
    T pixel[2];
    if (!ProjectCamPoint(intr, Xc.data(), pixel)) return false;
    residual[0] = pixel[0] - T(observed_.x());
    residual[1] = pixel[1] - T(observed_.y());
    return true;
  }

  std::array<double, kI> intr_;
  Eigen::Vector3d X_;
  Eigen::Vector2d observed_;
};

}  // namespace

bool BumpOptions::Check(std::string* why) const {
  if (!(max_displacement_px > 0)) {
    if (why) *why = "max_displacement_px must be > 0";
    return false;
  }
  if (min_sightings < 3) {
    if (why) *why = "min_sightings must be >= 3";
    return false;
  }
  return true;
}

BumpSummary CheckBump(const std::vector<FixedCamera>& saved, const WandModel& wand,
                      const std::vector<WandSighting>& sightings, const BumpOptions& options) {
  BumpSummary out;
  std::string why;
  if (!wand.IsValid(&why) || !options.Check(&why)) {
    out.message = why;
    return out;
  }
  const int C = static_cast<int>(saved.size());
  if (C < 3) {
    out.message = "bump check needs at least 3 calibrated cameras, got " + std::to_string(C);
    return out;
  }
  why = CheckSightings(C, wand, sightings);
  if (!why.empty()) {
    out.message = why;
    return out;
  }
  const int K = wand.num_markers();
  const SightingIndex index(C, sightings);
  std::vector<bool> moved(C, false);
  out.cameras.resize(C);
  for (int pass = 0; pass < C; ++pass) {
    for (int c = 0; c < C; ++c) {
      BumpCamera& b = out.cameras[c];
      b = BumpCamera{};
      b.id = saved[c].id;
      std::vector<Eigen::Vector3d> X;
      std::vector<Eigen::Vector2d> px;
      for (const auto& [f, idx] : index.of_frame) {
        int own = -1;
        std::vector<int> others;
        for (int i : idx) {
          const int d = sightings[i].camera;
          if (d == c) own = i;
          else if (!moved[d]) others.push_back(i);
        }
        if (own < 0 || others.size() < 2) continue;
        ++b.num_sightings;
        std::vector<const FixedCamera*> cams;
        for (int i : others) cams.push_back(&saved[sightings[i].camera]);
        for (int k = 0; k < K; ++k) {
          std::vector<Eigen::Vector2d> p;
          for (int i : others) p.push_back(sightings[i].pixels.row(k).transpose());
          const auto Xk = TriangulatePoint(cams, p);
          if (!Xk) continue;
          X.push_back(*Xk);
          px.push_back(sightings[own].pixels.row(k).transpose());
        }
      }
      if (b.num_sightings < options.min_sightings) continue;
      b.judged = true;
      std::array<double, 6> pose = PoseParams(saved[c].cam_from_world);
      ceres::Problem problem;
      for (size_t j = 0; j < X.size(); ++j) {
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ResectionCost, 2, 6>(
                                     new ResectionCost(saved[c].intrinsics, X[j], px[j])),
                                 new ceres::HuberLoss(1.0), pose.data());
      }
      ceres::Solver::Options so;
      so.linear_solver_type = ceres::DENSE_QR;
      so.max_num_iterations = 50;
      ceres::Solver::Summary summary;
      ceres::Solve(so, &problem, &summary);
      FixedCamera refit = saved[c];
      refit.cam_from_world = Rigidd::FromParams(pose.data());
      double ss_saved = 0, ss_refit = 0, disp = 0;
      for (size_t j = 0; j < X.size(); ++j) {
        const Eigen::Vector2d a = ProjectPx(saved[c], X[j]), r = ProjectPx(refit, X[j]);
        ss_saved += (a - px[j]).squaredNorm();
        ss_refit += (r - px[j]).squaredNorm();
        disp += (a - r).norm();
      }
      const double n = static_cast<double>(std::max<size_t>(X.size(), 1));
      b.rms_saved_px = std::sqrt(ss_saved / (2 * n));
      b.rms_refit_px = std::sqrt(ss_refit / (2 * n));
      b.displacement_px = disp / n;
      const Eigen::Matrix3d dR = refit.cam_from_world.R * saved[c].cam_from_world.R.transpose();
      b.rotation_deg = Eigen::AngleAxisd(dR).angle() * 180.0 / M_PI;
      b.translation_mm = (refit.Center() - saved[c].Center()).norm();
      b.moved = moved[c];
    }
    int worst = -1;
    for (int c = 0; c < C; ++c) {
      const BumpCamera& b = out.cameras[c];
      if (!moved[c] && b.judged && b.displacement_px > options.max_displacement_px &&
          (worst < 0 || b.displacement_px > out.cameras[worst].displacement_px)) {
        worst = c;
      }
    }
    if (worst < 0) break;
    moved[worst] = true;
  }
  int judged = 0;
  for (int c = 0; c < C; ++c) {
    out.cameras[c].moved = moved[c];
    if (moved[c]) out.moved.push_back(saved[c].id);
    judged += out.cameras[c].judged;
  }
  if (judged == 0) {
    out.status = CalibStatus::kTooFewObservations;
    out.message = "no camera saw the wand together with two others in " +
                  std::to_string(options.min_sightings) + " frames";
    return out;
  }
  out.status = CalibStatus::kSuccess;
  out.message = out.moved.empty() ? "no camera moved" : "moved: " + [&] {
    std::string s;
    for (const auto& m : out.moved) s += (s.empty() ? "" : ", ") + m;
    return s;
  }();
  return out;
}

}  // namespace ptm

// Step 3 of the wand calibration, the bundle adjustment in two stages, and the grade of its
// result (per-camera residuals, the wand length without the constraint), for fixed cameras and
// pan-tilt heads alike (wand_calibration_internal.h).
#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "ptm/calib/wand_calibration_internal.h"

namespace ptm::wand_detail {

namespace {

class CostCallback : public ceres::IterationCallback {
 public:
  CostCallback(int stage, std::vector<double>* costs,
               const std::function<void(int, int, double)>& f)
      : stage_(stage), costs_(costs), f_(f) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    costs_->push_back(s.cost);
    if (f_) f_(stage_, s.iteration, s.cost);
    return ceres::SOLVER_CONTINUE;
  }

 private:
  int stage_;
  std::vector<double>* costs_;
  const std::function<void(int, int, double)>& f_;
};

// Intrinsic parameters held by the options (indices into [alpha cx cy k1 k2 p1 p2]).
std::vector<int> HeldIntrinsics(const WandCalibrationOptions& options) {
  std::vector<int> held;
  if (!options.estimate_focal_and_center) held.insert(held.end(), {0, 1, 2});
  if (!options.estimate_radial_distortion) held.insert(held.end(), {3, 4});
  if (!options.estimate_tangential_distortion) held.insert(held.end(), {5, 6});
  return held;
}

// One Levenberg-Marquardt stage over the inlier sightings with Huber at loss_scale.
ceres::Solver::Summary SolveStage(const WandProblem& wp, WandPoses* poses,
                                  const std::vector<bool>& inlier, int stage, double loss_scale,
                                  const WandCalibrationOptions& options,
                                  std::vector<double>* costs) {
  const std::vector<int> held_intrinsics = HeldIntrinsics(options);
  ceres::Problem::Options po;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  ceres::HuberLoss loss(loss_scale);
  auto* ordering = new ceres::ParameterBlockOrdering;
  for (int f = 0; f < poses->size(); ++f) {
    double* wand_pose = poses->params[f].data();
    bool any = false;
    for (int i : poses->sightings[f]) {
      if (!inlier[i]) continue;
      any = true;
      wp.add_residuals(&problem, &loss, i, wand_pose);
    }
    if (any) {
      problem.SetManifold(wand_pose, new ceres::ProductManifold<ceres::EuclideanManifold<3>,
                                                                ceres::SphereManifold<3>>());
      ordering->AddElementToGroup(wand_pose, 0);
    }
  }
  for (size_t c = 0; c < wp.cameras.size(); ++c) {
    ordering->AddElementToGroup(wp.intrinsics[c], 1);
    ordering->AddElementToGroup(wp.cameras[c], 1);
    if (!held_intrinsics.empty()) {
      problem.SetManifold(wp.intrinsics[c], new ceres::SubsetManifold(kI, held_intrinsics));
    }
    wp.hold_gauge(&problem, static_cast<int>(c));
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.linear_solver_ordering.reset(ordering);
  so.max_num_iterations = options.max_num_iterations;
  so.function_tolerance = options.function_tolerance;
  so.num_threads = options.num_threads;
  CostCallback cb(stage, costs, options.progress);
  so.callbacks.push_back(&cb);
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  return summary;
}

}  // namespace

Adjustment AdjustInTwoStages(const WandProblem& problem, WandPoses* poses,
                             const std::vector<WandSighting>& sightings, int num_cameras,
                             const WandCalibrationOptions& options,
                             const std::string& outlier_hint) {
  Adjustment a;
  a.in_adjustment.assign(sightings.size(), false);
  for (int f = 0; f < poses->size(); ++f) {
    for (int i : poses->sightings[f]) a.in_adjustment[i] = true;
  }
  a.inlier = a.in_adjustment;

  // Residuals at the initial values, per camera.
  std::vector<double> initial_ss(num_cameras, 0.0);
  std::vector<int> initial_n(num_cameras, 0);
  for (size_t i = 0; i < sightings.size(); ++i) {
    if (!a.in_adjustment[i]) continue;
    std::vector<double> nr;
    problem.residual_norms(static_cast<int>(i), &nr);
    for (double v : nr) {
      if (std::isfinite(v)) {
        initial_ss[sightings[i].camera] += v * v;
        ++initial_n[sightings[i].camera];
      }
    }
  }
  a.initial_rms_px.resize(num_cameras);
  for (int c = 0; c < num_cameras; ++c) {
    a.initial_rms_px[c] = initial_n[c] ? std::sqrt(initial_ss[c] / (2.0 * initial_n[c])) : 0.0;
  }

  const ceres::Solver::Summary s1 =
      SolveStage(problem, poses, a.inlier, 0, options.coarse_loss_scale_px, options,
                 &a.cost_per_iteration);
  a.iterations = static_cast<int>(s1.iterations.size());
  a.first_fine_iteration = static_cast<int>(a.cost_per_iteration.size());

  // Outliers: a sighting goes when any of its markers is off by more than the threshold.
  int dropped = 0, used = 0;
  for (size_t i = 0; i < sightings.size(); ++i) {
    if (!a.in_adjustment[i]) continue;
    ++used;
    std::vector<double> nr;
    problem.residual_norms(static_cast<int>(i), &nr);
    if (*std::max_element(nr.begin(), nr.end()) > options.outlier_threshold_px) {
      a.inlier[i] = false;
      ++dropped;
    }
  }
  if (dropped > options.max_outlier_fraction * used) {
    a.status = CalibStatus::kTooManyOutliers;
    std::ostringstream s;
    s << dropped << " of " << used << " sightings have a residual above "
      << options.outlier_threshold_px << " px after the first stage (" << outlier_hint << ")";
    a.message = s.str();
    return a;
  }

  const ceres::Solver::Summary s2 = SolveStage(problem, poses, a.inlier, 1, options.loss_scale_px,
                                               options, &a.cost_per_iteration);
  a.iterations += static_cast<int>(s2.iterations.size());
  if (!s2.IsSolutionUsable()) {
    a.status = CalibStatus::kNotConverged;
    a.message = "bundle adjustment failed: " + s2.message;
  }
  return a;
}

double GradeCameras(const std::vector<std::string>& ids,
                    const std::vector<std::vector<int>>& of_camera, const Adjustment& adjustment,
                    const WandProblem& problem, double suspect_rms_factor, int min_kept,
                    std::vector<WandCameraQuality>* quality) {
  const int C = static_cast<int>(ids.size());
  quality->assign(C, WandCameraQuality{});
  std::vector<double> rms(C);
  double all_ss = 0;
  int all_n = 0;
  for (int c = 0; c < C; ++c) {
    WandCameraQuality& q = (*quality)[c];
    q.id = ids[c];
    q.initial_rms_px = adjustment.initial_rms_px[c];
    std::vector<double> norms;
    for (int i : of_camera[c]) {
      if (!adjustment.in_adjustment[i]) continue;
      if (!adjustment.inlier[i]) {
        ++q.num_outliers;
        continue;
      }
      ++q.num_sightings;
      problem.residual_norms(i, &norms);
    }
    double ss = 0;
    for (double v : norms) ss += v * v;
    q.rms_px = norms.empty() ? 0.0 : std::sqrt(ss / (2.0 * norms.size()));
    q.p95_px = Percentile(norms, 0.95);
    rms[c] = q.rms_px;
    all_ss += ss;
    all_n += static_cast<int>(norms.size());
  }
  const double median_rms = Percentile(rms, 0.5);
  for (WandCameraQuality& q : *quality) {
    std::ostringstream s;
    if (q.rms_px > suspect_rms_factor * median_rms) {
      s << "RMS " << q.rms_px << " px is above " << suspect_rms_factor
        << " x the median camera's (" << median_rms << " px)";
    } else if (q.num_outliers > 0.1 * (q.num_outliers + q.num_sightings)) {
      s << q.num_outliers << " of " << (q.num_outliers + q.num_sightings) << " sightings dropped";
    } else if (q.num_sightings < min_kept) {
      s << "only " << q.num_sightings << " sightings kept";
    }
    q.why_suspect = s.str();
    q.suspect = !q.why_suspect.empty();
  }
  return all_n ? std::sqrt(all_ss / (2.0 * all_n)) : 0.0;
}

LengthGrade GradeWandLength(const WandPoses& poses, const std::vector<WandSighting>& sightings,
                            const std::vector<bool>& inlier, const WandModel& wand,
                            const ViewOfSighting& view) {
  const int K = wand.num_markers();
  const double L = wand.length_mm();
  LengthGrade g;
  std::vector<double> errs, abs_errs;
  for (int f = 0; f < poses.size(); ++f) {
    std::vector<FixedCamera> views;
    std::vector<Eigen::Vector2d> p0, p1;
    for (int i : poses.sightings[f]) {
      if (!inlier[i]) continue;
      views.push_back(view(i));
      p0.push_back(sightings[i].pixels.row(0).transpose());
      p1.push_back(sightings[i].pixels.row(K - 1).transpose());
    }
    if (views.size() < 2) continue;
    std::vector<const FixedCamera*> cams;
    for (const FixedCamera& v : views) cams.push_back(&v);
    const auto X0 = TriangulatePoint(cams, p0), X1 = TriangulatePoint(cams, p1);
    if (!X0 || !X1) continue;
    const double e = (*X1 - *X0).norm() - L;
    g.frames.push_back(poses.frames[f]);
    errs.push_back(e);
    abs_errs.push_back(std::abs(e));
  }
  g.error_mm = Eigen::Map<Eigen::VectorXd>(errs.data(), static_cast<Eigen::Index>(errs.size()));
  g.mean_abs_mm = abs_errs.empty() ? 0.0
                                   : std::accumulate(abs_errs.begin(), abs_errs.end(), 0.0) /
                                         static_cast<double>(abs_errs.size());
  g.p95_abs_mm = Percentile(abs_errs, 0.95);
  return g;
}

}  // namespace ptm::wand_detail

#include "ptm/calib/pan_tilt_calibration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>

#include <Eigen/SVD>
#include <ceres/ceres.h>

namespace ptm {

namespace {

constexpr int kI = Intrinsics::kNumParams;  // 7
constexpr int kH = PanTiltHead::kNumParams;  // 20

// ---- Cost functors ----------------------------------------------------------------------------

// Reprojection residual (px) of a known world point at joint angles (pan, tilt).
struct ReprojectionCost {
  ReprojectionCost(double pan, double tilt, const Eigen::Vector3d& point, const Eigen::Vector2d& px)
      : pan_(pan), tilt_(tilt), point_(point), observed_(px) {}

  template <typename T>
  bool operator()(const T* intr, const T* head, T* residual) const {
    const Rigid<T> cam_from_world = CamFromWorld<T>(head, T(pan_), T(tilt_));
    const Vec3<T> point_in_cam = cam_from_world * point_.cast<T>();
    T pixel[2];
    if (!ProjectCamPoint(intr, point_in_cam.data(), pixel)) return false;
    residual[0] = pixel[0] - T(observed_.x());
    residual[1] = pixel[1] - T(observed_.y());
    return true;
  }

  static ceres::CostFunction* Create(double pan, double tilt, const Eigen::Vector3d& point,
                                     const Eigen::Vector2d& px) {
    return new ceres::AutoDiffCostFunction<ReprojectionCost, 2, kI, kH>(
        new ReprojectionCost(pan, tilt, point, px));
  }

  double pan_, tilt_;
  Eigen::Vector3d point_;
  Eigen::Vector2d observed_;
};

// The same residual with the head chain shared per orientation. The chain (two angle-axis
// rotations, two DH links, an inverse) is most of the cost of a residual, and all markers seen at
// one (pan, tilt) share it: PoseCache keeps cam_from_world as Jets over the 20 head parameters per
// orientation, recomputed when the head values change (once per Jacobian evaluation), and each
// residual only transforms its point and projects it (projection differentiated by a 10-wide Jet:
// 7 intrinsics + the 3 camera-frame coordinates, chained with the cached pose derivatives).
// Gives the same values and derivatives as ReprojectionCost (tested).
using HeadJet = ceres::Jet<double, kH>;

class PoseCache {
 public:
  explicit PoseCache(std::vector<std::pair<double, double>> angles)
      : angles_(std::move(angles)), keys_(angles_.size()), poses_(angles_.size()),
        valid_(angles_.size(), false), locks_(new std::mutex[angles_.size()]) {}

  // cam_from_world at orientation k as Jets of the head parameters (thread-safe per entry).
  const Rigid<HeadJet>& Get(int k, const double* head) {
    std::lock_guard<std::mutex> lock(locks_[k]);
    if (!valid_[k] || !std::equal(head, head + kH, keys_[k].begin())) {
      HeadJet h[kH];
      for (int i = 0; i < kH; ++i) h[i] = HeadJet(head[i], i);
      poses_[k] = CamFromWorld<HeadJet>(h, HeadJet(angles_[k].first), HeadJet(angles_[k].second));
      std::copy(head, head + kH, keys_[k].begin());
      valid_[k] = true;
    }
    return poses_[k];
  }
  double pan(int k) const { return angles_[k].first; }
  double tilt(int k) const { return angles_[k].second; }

 private:
  std::vector<std::pair<double, double>> angles_;
  std::vector<std::array<double, kH>> keys_;
  std::vector<Rigid<HeadJet>> poses_;
  std::vector<bool> valid_;
  std::unique_ptr<std::mutex[]> locks_;
};

class CachedReprojectionCost : public ceres::SizedCostFunction<2, kI, kH> {
 public:
  CachedReprojectionCost(PoseCache* cache, int orientation, const Eigen::Vector3d& point,
                         const Eigen::Vector2d& px)
      : cache_(cache), k_(orientation), point_(point), observed_(px) {}

  bool Evaluate(double const* const* params, double* residuals, double** jacobians) const override {
    const double* intr = params[0];
    const double* head = params[1];
    if (jacobians == nullptr || (jacobians[0] == nullptr && jacobians[1] == nullptr)) {
      const Rigidd cam_from_world = CamFromWorld<double>(head, cache_->pan(k_), cache_->tilt(k_));
      const Eigen::Vector3d pc = cam_from_world * point_;
      double px[2];
      if (!ProjectCamPoint(intr, pc.data(), px)) return false;
      residuals[0] = px[0] - observed_.x();
      residuals[1] = px[1] - observed_.y();
      return true;
    }
    const Rigid<HeadJet>& pose = cache_->Get(k_, head);
    Vec3<HeadJet> pc;
    for (int r = 0; r < 3; ++r)
      pc[r] = pose.R(r, 0) * point_.x() + pose.R(r, 1) * point_.y() + pose.R(r, 2) * point_.z() +
              pose.t[r];
    using J10 = ceres::Jet<double, kI + 3>;
    J10 in[kI], p[3], px[2];
    for (int i = 0; i < kI; ++i) in[i] = J10(intr[i], i);
    for (int j = 0; j < 3; ++j) p[j] = J10(pc[j].a, kI + j);
    if (!ProjectCamPoint(in, p, px)) return false;
    residuals[0] = px[0].a - observed_.x();
    residuals[1] = px[1].a - observed_.y();
    for (int r = 0; r < 2; ++r) {
      if (jacobians[0])
        for (int i = 0; i < kI; ++i) jacobians[0][r * kI + i] = px[r].v[i];
      if (jacobians[1]) {
        for (int i = 0; i < kH; ++i)
          jacobians[1][r * kH + i] = px[r].v[kI] * pc[0].v[i] + px[r].v[kI + 1] * pc[1].v[i] +
                                     px[r].v[kI + 2] * pc[2].v[i];
      }
    }
    return true;
  }

 private:
  PoseCache* cache_;
  int k_;
  Eigen::Vector3d point_;
  Eigen::Vector2d observed_;
};

// Same with the marker position a parameter (bundle adjustment of the frame).
struct ReprojectionFreePointCost {
  ReprojectionFreePointCost(double pan, double tilt, const Eigen::Vector2d& px)
      : pan_(pan), tilt_(tilt), observed_(px) {}

  template <typename T>
  bool operator()(const T* intr, const T* head, const T* point, T* residual) const {
    const Rigid<T> cam_from_world = CamFromWorld<T>(head, T(pan_), T(tilt_));
    const Vec3<T> point_in_cam = cam_from_world * Vec3<T>(point[0], point[1], point[2]);
    T pixel[2];
    if (!ProjectCamPoint(intr, point_in_cam.data(), pixel)) return false;
    residual[0] = pixel[0] - T(observed_.x());
    residual[1] = pixel[1] - T(observed_.y());
    return true;
  }

  double pan_, tilt_;
  Eigen::Vector2d observed_;
};

// Prior (X - X_known) / sigma on a marker position: the frame fixes the gauge of the joint problem.
struct PointPriorCost {
  PointPriorCost(const Eigen::Vector3d& known, double sigma_mm) : known_(known), sigma_(sigma_mm) {}
  template <typename T>
  bool operator()(const T* point, T* residual) const {
    for (int k = 0; k < 3; ++k) residual[k] = (point[k] - T(known_[k])) / T(sigma_);
    return true;
  }
  Eigen::Vector3d known_;
  double sigma_;
};

// Residual of one observation at double parameters; false when behind the camera.
bool Residual(const double* intr, const double* head, const PanTiltObservation& obs,
              const Eigen::Vector3d& point, Eigen::Vector2d* r) {
  const Rigidd cam_from_world = CamFromWorld<double>(head, obs.pan_rad, obs.tilt_rad);
  const Eigen::Vector3d pc = cam_from_world * point;
  double px[2];
  if (!ProjectCamPoint(intr, pc.data(), px)) return false;
  *r = Eigen::Vector2d(px[0], px[1]) - obs.pixel;
  return true;
}

// ---- Parameter bookkeeping -------------------------------------------------------------------

const char* kUnits[kNumCameraParams] = {
    "px", "px", "px", "", "", "", "",                 // intrinsics
    "rad", "rad", "rad", "mm", "mm", "mm",            // base
    "rad", "rad", "mm", "mm",                         // pan link
    "rad", "rad", "mm", "mm",                         // tilt link
    "rad", "rad", "rad", "mm", "mm", "mm"};           // mount

bool IsAngle(int i) { return std::string(kUnits[i]) == "rad"; }
bool IsLength(int i) { return std::string(kUnits[i]) == "mm"; }

// Which of the 27 parameters are free in one solve.
struct FreeMask {
  std::array<bool, kNumCameraParams> free{};
  int count() const { return static_cast<int>(std::count(free.begin(), free.end(), true)); }
};

FreeMask AllAtOnceMask(const PanTiltCalibrationOptions& o) {
  FreeMask m;
  m.free.fill(true);
  for (int i : HeadGaugeFixedIndices()) m.free[kI + i] = false;
  if (!o.estimate_radial_distortion) m.free[3] = m.free[4] = false;
  if (!o.estimate_tangential_distortion) m.free[5] = m.free[6] = false;
  return m;
}

// Sets the manifold / constness of a block from the mask entries [offset, offset + size).
void ApplyMask(ceres::Problem* problem, double* block, int size, const FreeMask& mask, int offset) {
  std::vector<int> fixed;
  for (int i = 0; i < size; ++i)
    if (!mask.free[offset + i]) fixed.push_back(i);
  if (static_cast<int>(fixed.size()) == size) {
    problem->SetParameterBlockConstant(block);
  } else if (!fixed.empty()) {
    problem->SetManifold(block, new ceres::SubsetManifold(size, fixed));
  }
}

// Records the plain reprojection RMS and the robust cost after every iteration.
class RmsCallback : public ceres::IterationCallback {
 public:
  RmsCallback(const double* intr, const double* head, const std::vector<PanTiltObservation>* obs,
              const std::vector<Eigen::Vector3d>* points, std::vector<double>* cost,
              std::vector<double>* rms)
      : intr_(intr), head_(head), obs_(obs), points_(points), cost_(cost), rms_(rms) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (!s.step_is_successful && s.iteration > 0) return ceres::SOLVER_CONTINUE;
    double sum = 0;
    int n = 0;
    for (size_t i = 0; i < obs_->size(); ++i) {
      Eigen::Vector2d r;
      if (Residual(intr_, head_, (*obs_)[i], (*points_)[i], &r)) {
        sum += r.squaredNorm();
        n += 2;
      }
    }
    cost_->push_back(s.cost);
    rms_->push_back(n ? std::sqrt(sum / n) : NAN);
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const double* intr_;
  const double* head_;
  const std::vector<PanTiltObservation>* obs_;
  const std::vector<Eigen::Vector3d>* points_;
  std::vector<double>* cost_;
  std::vector<double>* rms_;
};

ceres::LossFunction* MakeLoss(RobustLoss kind, double scale) {
  switch (kind) {
    case RobustLoss::kHuber: return new ceres::HuberLoss(scale);
    case RobustLoss::kCauchy: return new ceres::CauchyLoss(scale);
    case RobustLoss::kNone: break;
  }
  return nullptr;
}

std::string Fmt(double v, int precision = 4) {
  std::ostringstream os;
  os.precision(precision);
  os << v;
  return os.str();
}

// Input checks shared by the single-camera solvers. Fills `points` (frame position per
// observation) and the counts of `summary`; returns false with status/message set on failure.
bool CheckInput(const Camera& initial, const CalibrationFrame& frame,
                const std::vector<PanTiltObservation>& observations,
                const PanTiltCalibrationOptions& options, std::vector<Eigen::Vector3d>* points,
                PanTiltCalibrationSummary* s) {
  auto fail = [&](CalibStatus st, const std::string& msg) {
    s->status = st;
    s->message = "camera '" + initial.id() + "': " + msg;
    return false;
  };
  std::string why;
  if (!options.Check(&why)) return fail(CalibStatus::kInvalidInput, "options: " + why);
  if (!frame.IsValid(&why)) return fail(CalibStatus::kInvalidInput, "calibration frame: " + why);
  if (!initial.intrinsics().IsValid(&why))
    return fail(CalibStatus::kInvalidInput, "initial intrinsics: " + why);
  if (!initial.head().IsValid(&why)) return fail(CalibStatus::kInvalidInput, "initial head: " + why);

  std::set<std::pair<double, double>> orientations;
  std::set<int> markers;
  double pan_lo = INFINITY, pan_hi = -INFINITY, tilt_lo = INFINITY, tilt_hi = -INFINITY;
  points->clear();
  const auto intr0 = initial.intrinsics().ToParams();
  const auto head0 = initial.head().ToParams();
  for (size_t i = 0; i < observations.size(); ++i) {
    const PanTiltObservation& o = observations[i];
    const std::string where = "observation " + std::to_string(i) + " (marker " +
                              std::to_string(o.marker_id) + ")";
    if (!std::isfinite(o.pan_rad) || !std::isfinite(o.tilt_rad) || !o.pixel.allFinite())
      return fail(CalibStatus::kInvalidInput, where + " has a non-finite angle or pixel");
    const int row = frame.IndexOf(o.marker_id);
    if (row < 0)
      return fail(CalibStatus::kInvalidInput,
                  where + ": marker id " + std::to_string(o.marker_id) +
                      " is not in the calibration frame (" + std::to_string(frame.num_markers()) +
                      " markers)");
    points->push_back(frame.points_in_world.row(row).transpose());
    Eigen::Vector2d r;
    if (!Residual(intr0.data(), head0.data(), o, points->back(), &r))
      return fail(CalibStatus::kInvalidInput,
                  where + " at pan " + Fmt(o.pan_rad) + " tilt " + Fmt(o.tilt_rad) +
                      " rad is behind the initial camera: the initial configuration is too far "
                      "from the truth or the joint angles are in the wrong unit/sign");
    orientations.insert({o.pan_rad, o.tilt_rad});
    markers.insert(o.marker_id);
    pan_lo = std::min(pan_lo, o.pan_rad);
    pan_hi = std::max(pan_hi, o.pan_rad);
    tilt_lo = std::min(tilt_lo, o.tilt_rad);
    tilt_hi = std::max(tilt_hi, o.tilt_rad);
  }
  s->num_observations = static_cast<int>(observations.size());
  s->num_orientations = static_cast<int>(orientations.size());
  s->num_markers = static_cast<int>(markers.size());
  if (s->num_observations < options.min_observations)
    return fail(CalibStatus::kTooFewObservations,
                std::to_string(s->num_observations) + " observations, need at least " +
                    std::to_string(options.min_observations) + " for " +
                    std::to_string(AllAtOnceMask(options).count()) + " parameters");
  if (s->num_orientations < options.min_orientations)
    return fail(CalibStatus::kTooFewObservations,
                std::to_string(s->num_orientations) + " distinct pan/tilt orientations, need " +
                    std::to_string(options.min_orientations));
  if (s->num_markers < options.min_markers)
    return fail(CalibStatus::kTooFewObservations,
                std::to_string(s->num_markers) + " distinct markers observed, need " +
                    std::to_string(options.min_markers));
  if (pan_hi - pan_lo < options.min_joint_span_rad)
    return fail(CalibStatus::kUnobservable,
                "the sweep moves the pan joint over only " + Fmt(pan_hi - pan_lo) +
                    " rad (need " + Fmt(options.min_joint_span_rad) +
                    "): the pan axis cannot be separated from the tilt link and mount "
                    "(head.base.*, head.tilt.alpha, head.tilt.a unobservable)");
  if (tilt_hi - tilt_lo < options.min_joint_span_rad)
    return fail(CalibStatus::kUnobservable,
                "the sweep moves the tilt joint over only " + Fmt(tilt_hi - tilt_lo) +
                    " rad (need " + Fmt(options.min_joint_span_rad) +
                    "): the tilt axis cannot be separated from the camera mount "
                    "(head.tilt.alpha, head.tilt.a, head.mount.* unobservable)");
  return true;
}

void FillParameters(const std::array<double, kI>& intr, const std::array<double, kH>& head,
                    const FreeMask& mask, PanTiltCalibrationSummary* s) {
  s->parameters.clear();
  const auto& names = CameraParamNames();
  const std::set<int> gauge(HeadGaugeFixedIndices().begin(), HeadGaugeFixedIndices().end());
  for (int i = 0; i < kNumCameraParams; ++i) {
    ParameterEstimate p;
    p.name = names[i];
    p.unit = kUnits[i];
    p.value = i < kI ? intr[i] : head[i - kI];
    p.fixed = !mask.free[i];
    p.sigma = p.fixed ? 0.0 : NAN;
    if (p.fixed)
      p.note = (i >= kI && gauge.count(i - kI)) ? "gauge: absorbed by base/mount"
                                                : "held by the options / stage";
    s->parameters.push_back(p);
  }
}

// Solves one stage with the parameters of `mask` free. Appends iteration traces to `s`.
bool SolveStage(double* intr, double* head, const std::vector<PanTiltObservation>& obs,
                const std::vector<Eigen::Vector3d>& points, const FreeMask& mask,
                const PanTiltCalibrationOptions& o, bool two_stage_loss,
                PanTiltCalibrationSummary* s, ceres::Problem** problem_out,
                std::unique_ptr<ceres::Problem>* owner, std::unique_ptr<PoseCache>* cache) {
  ceres::Problem::Options po;
  po.enable_fast_removal = true;
  auto problem = std::make_unique<ceres::Problem>(po);
  auto* loss = new ceres::LossFunctionWrapper(
      two_stage_loss ? new ceres::HuberLoss(o.coarse_loss_scale_px)
                     : MakeLoss(o.robust_loss, o.loss_scale_px),
      ceres::TAKE_OWNERSHIP);
  // The problem owns the loss wrapper once (shared by all residuals).
  std::vector<ceres::ResidualBlockId> blocks(obs.size());
  std::map<std::pair<double, double>, int> orientation_index;
  std::vector<std::pair<double, double>> angles;
  std::vector<int> orientation(obs.size());
  for (size_t i = 0; i < obs.size(); ++i) {
    const auto key = std::make_pair(obs[i].pan_rad, obs[i].tilt_rad);
    const auto it = orientation_index.emplace(key, static_cast<int>(angles.size())).first;
    if (it->second == static_cast<int>(angles.size())) angles.push_back(key);
    orientation[i] = it->second;
  }
  cache->reset(new PoseCache(angles));
  for (size_t i = 0; i < obs.size(); ++i)
    blocks[i] = problem->AddResidualBlock(
        o.share_orientation_poses
            ? static_cast<ceres::CostFunction*>(new CachedReprojectionCost(
                  cache->get(), orientation[i], points[i], obs[i].pixel))
            : ReprojectionCost::Create(obs[i].pan_rad, obs[i].tilt_rad, points[i], obs[i].pixel),
        loss, intr, head);
  ApplyMask(problem.get(), intr, kI, mask, 0);
  ApplyMask(problem.get(), head, kH, mask, kI);

  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = o.max_num_iterations;
  so.function_tolerance = o.function_tolerance;
  so.parameter_tolerance = o.parameter_tolerance;
  so.gradient_tolerance = o.gradient_tolerance;
  so.num_threads = o.num_threads;
  so.logging_type = ceres::SILENT;
  so.update_state_every_iteration = true;
  RmsCallback cb(intr, head, &obs, &points, &s->cost_per_iteration, &s->rms_per_iteration_px);
  so.callbacks.push_back(&cb);

  // Stages: coarse Huber, fine robust loss, then (if any) the same without the observations
  // whose residual exceeds outlier_threshold_px: a down-weighted outlier still pulls a little
  // (Cauchy influence ~ c^2 / r), removing it makes the result that of the inliers alone.
  const int stages = two_stage_loss ? 3 : 2;
  for (int stage = 0; stage < stages; ++stage) {
    if (stage == stages - 2 && two_stage_loss) {
      loss->Reset(MakeLoss(o.robust_loss, o.loss_scale_px), ceres::TAKE_OWNERSHIP);
      s->first_fine_iteration = static_cast<int>(s->cost_per_iteration.size());
    }
    if (stage == stages - 1) {
      int removed = 0;
      for (size_t i = 0; i < obs.size(); ++i) {
        Eigen::Vector2d r;
        if (!Residual(intr, head, obs[i], points[i], &r) || r.norm() > o.outlier_threshold_px) {
          problem->RemoveResidualBlock(blocks[i]);
          ++removed;
        }
      }
      if (removed == 0) break;
      // Too few left to solve: leave it to the outlier-fraction check.
      if (static_cast<int>(obs.size()) - removed < o.min_observations) break;
    }
    ceres::Solver::Summary cs;
    ceres::Solve(so, problem.get(), &cs);
    s->iterations += static_cast<int>(cs.iterations.size()) - 1;
    if (cs.termination_type == ceres::FAILURE || !cs.IsSolutionUsable()) {
      s->status = CalibStatus::kNotConverged;
      s->message = "camera '" + s->camera_id + "': Ceres failed: " + cs.message;
      return false;
    }
    if (cs.termination_type == ceres::NO_CONVERGENCE)
      s->warnings.push_back("stage " + std::to_string(stage + 1) + " stopped at the iteration cap (" +
                            std::to_string(o.max_num_iterations) + ")");
  }
  *problem_out = problem.get();
  *owner = std::move(problem);
  return true;
}

// Residuals, inliers, RMS of the current estimate.
void Evaluate(const double* intr, const double* head, const std::vector<PanTiltObservation>& obs,
              const std::vector<Eigen::Vector3d>& points, const PanTiltCalibrationOptions& o,
              PanTiltCalibrationSummary* s) {
  const int n = static_cast<int>(obs.size());
  s->residuals_px.resize(n, 2);
  s->inlier.assign(n, false);
  double sum = 0;
  int num_in = 0;
  s->max_residual_px = 0;
  for (int i = 0; i < n; ++i) {
    Eigen::Vector2d r;
    if (!Residual(intr, head, obs[i], points[i], &r)) {
      s->residuals_px.row(i).setConstant(NAN);
      continue;
    }
    s->residuals_px.row(i) = r.transpose();
    if (r.norm() <= o.outlier_threshold_px) {
      s->inlier[i] = true;
      sum += r.squaredNorm();
      ++num_in;
      s->max_residual_px = std::max(s->max_residual_px, r.norm());
    }
  }
  s->num_inliers = num_in;
  s->rms_px = num_in ? std::sqrt(sum / (2.0 * num_in)) : NAN;
}

// Observability from the column-scaled Jacobian's SVD, then the covariance.
void Uncertainty(ceres::Problem* problem, double* intr, double* head, const FreeMask& mask,
                 const PanTiltCalibrationOptions& o, PanTiltCalibrationSummary* s) {
  const auto& names = CameraParamNames();
  std::vector<int> free_index;  // tangent column -> parameter index
  for (int i = 0; i < kNumCameraParams; ++i)
    if (mask.free[i]) free_index.push_back(i);
  std::vector<double*> blocks;
  if (!problem->IsParameterBlockConstant(intr)) blocks.push_back(intr);
  if (!problem->IsParameterBlockConstant(head)) blocks.push_back(head);

  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = blocks;
  ceres::CRSMatrix crs;
  double cost = 0;
  problem->Evaluate(eo, &cost, nullptr, nullptr, &crs);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r)
    for (int k = crs.rows[r]; k < crs.rows[r + 1]; ++k) J(r, crs.cols[k]) = crs.values[k];
  const int p = static_cast<int>(J.cols());
  std::vector<bool> unobservable(kNumCameraParams, false);
  if (p != static_cast<int>(free_index.size())) {
    s->warnings.push_back("internal: Jacobian has " + std::to_string(p) + " columns, expected " +
                          std::to_string(free_index.size()));
    return;
  }
  Eigen::VectorXd scale = J.colwise().norm().transpose();
  for (int c = 0; c < p; ++c) {
    if (scale[c] <= 0) {
      unobservable[free_index[c]] = true;
      s->unobservable.push_back(names[free_index[c]] + ": no observation depends on it");
      scale[c] = 1;
    }
  }
  const Eigen::MatrixXd Js = J * scale.cwiseInverse().asDiagonal();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(Js, Eigen::ComputeThinV);
  const Eigen::VectorXd sv = svd.singularValues();
  for (int k = 0; k < p; ++k) {
    if (sv[k] > o.min_relative_singular_value * sv[0]) continue;
    std::string involved;
    const Eigen::VectorXd v = svd.matrixV().col(k);
    for (int c = 0; c < p; ++c) {
      if (std::abs(v[c]) < 0.2) continue;
      unobservable[free_index[c]] = true;
      involved += (involved.empty() ? "" : ", ") + names[free_index[c]];
    }
    s->unobservable.push_back("direction with relative singular value " + Fmt(sv[k] / sv[0], 2) +
                              " mixes {" + involved + "}: the data cannot separate them");
  }
  // sigma0^2 from the inliers; the covariance of Ceres assumes unit-variance residuals.
  const int dof = 2 * s->num_inliers - p;
  double sum = 0;
  for (int i = 0; i < s->residuals_px.rows(); ++i)
    if (s->inlier[i]) sum += s->residuals_px.row(i).squaredNorm();
  s->sigma0_px = dof > 0 ? std::sqrt(sum / dof) : NAN;

  const bool any_unobservable = std::count(unobservable.begin(), unobservable.end(), true) > 0;
  if (o.compute_covariance && !any_unobservable) {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.num_threads = o.num_threads;
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> pairs;
    pairs.push_back({intr, intr});
    pairs.push_back({intr, head});
    pairs.push_back({head, head});
    if (cov.Compute(pairs, problem)) {
      Eigen::Matrix<double, kI, kI, Eigen::RowMajor> cii;
      Eigen::Matrix<double, kI, kH, Eigen::RowMajor> cih;
      Eigen::Matrix<double, kH, kH, Eigen::RowMajor> chh;
      cov.GetCovarianceBlock(intr, intr, cii.data());
      cov.GetCovarianceBlock(intr, head, cih.data());
      cov.GetCovarianceBlock(head, head, chh.data());
      s->covariance.resize(kNumCameraParams, kNumCameraParams);
      s->covariance << cii, cih, cih.transpose(), chh;
      s->covariance *= s->sigma0_px * s->sigma0_px;
      for (int i = 0; i < kNumCameraParams; ++i)
        s->parameters[i].sigma = mask.free[i] ? std::sqrt(std::max(0.0, s->covariance(i, i))) : 0.0;
    } else {
      // Rank-deficient in the unscaled metric: name the weakest direction of the scaled SVD.
      const int k = p - 1;
      std::string involved;
      const Eigen::VectorXd v = svd.matrixV().col(k);
      for (int c = 0; c < p; ++c) {
        if (std::abs(v[c]) < 0.2) continue;
        unobservable[free_index[c]] = true;
        involved += (involved.empty() ? "" : ", ") + names[free_index[c]];
      }
      s->unobservable.push_back("the covariance is rank-deficient (ceres::Covariance failed); "
                                "weakest direction (relative singular value " +
                                Fmt(sv[k] / sv[0], 2) + ") mixes {" + involved + "}");
    }
  }
  // Practically unobservable: sigma beyond the physically useful range.
  for (int i = 0; i < kNumCameraParams; ++i) {
    if (!mask.free[i] || unobservable[i] || !std::isfinite(s->parameters[i].sigma)) continue;
    const double sig = s->parameters[i].sigma;
    const double limit = IsAngle(i) ? o.max_sigma_rad : IsLength(i) ? o.max_sigma_mm
                         : i == 0   ? o.max_sigma_alpha_px
                                    : INFINITY;
    if (sig > limit) {
      unobservable[i] = true;
      s->unobservable.push_back(names[i] + ": sigma " + Fmt(sig, 3) + " " + kUnits[i] +
                                " exceeds " + Fmt(limit, 3) + " (weakly observable)");
    }
  }
  for (int i = 0; i < kNumCameraParams; ++i)
    if (unobservable[i]) s->parameters[i].note = "unobservable";
}

// Sanity checks that catch a calibration that fits but is wrong.
void SanityChecks(const Camera& initial, const PanTiltCalibrationOptions& o,
                  PanTiltCalibrationSummary* s) {
  const double a0 = initial.intrinsics().alpha;
  if (std::abs(s->intrinsics.alpha / a0 - 1.0) > o.max_alpha_change_fraction) {
    s->status = CalibStatus::kNotConverged;
    s->message = "camera '" + s->camera_id + "': focal length moved from " + Fmt(a0) + " to " +
                 Fmt(s->intrinsics.alpha) + " px (more than " +
                 Fmt(100 * o.max_alpha_change_fraction) + "%): wrong frame, units or association";
    return;
  }
  // Mirrored / upside-down: the pan axis must keep the direction of the initial configuration.
  const Eigen::Vector3d z0 = RotationFromAngleAxis(initial.head().base_rotation.data()).col(2);
  const Eigen::Vector3d z1 = RotationFromAngleAxis(s->head.base_rotation.data()).col(2);
  if (z0.dot(z1) < std::cos(0.5)) {
    s->status = CalibStatus::kNotConverged;
    s->message = "camera '" + s->camera_id + "': the pan axis turned by " +
                 Fmt(std::acos(std::clamp(z0.dot(z1), -1.0, 1.0))) +
                 " rad from the initial configuration (mirrored or upside-down world?)";
    return;
  }
  const Eigen::Vector3d c0 = initial.head().WorldFromCam(0, 0).t;
  const Eigen::Vector3d c1 = s->head.WorldFromCam(0, 0).t;
  if ((c1 - c0).norm() > 300.0)
    s->warnings.push_back("camera centre moved " + Fmt((c1 - c0).norm()) +
                          " mm from the initial configuration");
}

PanTiltCalibrationSummary Calibrate(const Camera& initial, const CalibrationFrame& frame,
                                    const std::vector<PanTiltObservation>& observations,
                                    const PanTiltCalibrationOptions& options, bool sequential) {
  PanTiltCalibrationSummary s;
  s.camera_id = initial.id();
  s.intrinsics = initial.intrinsics();
  s.head = initial.head();
  std::vector<Eigen::Vector3d> points;
  if (!CheckInput(initial, frame, observations, options, &points, &s)) return s;

  std::array<double, kI> intr = initial.intrinsics().ToParams();
  std::array<double, kH> head = CanonicalHeadParams(initial.head().ToParams().data());
  {
    double sum = 0;
    for (size_t i = 0; i < observations.size(); ++i) {
      Eigen::Vector2d r;
      Residual(intr.data(), head.data(), observations[i], points[i], &r);
      sum += r.squaredNorm();
    }
    s.initial_rms_px = std::sqrt(sum / (2.0 * observations.size()));
  }

  const FreeMask all = AllAtOnceMask(options);
  std::vector<FreeMask> stages;
  if (!sequential) {
    stages.push_back(all);
  } else {
    FreeMask pan_axis, tilt_axis, camera;
    for (int i = 0; i < 6; ++i) pan_axis.free[kI + i] = true;                  // base
    tilt_axis.free[kI + 11] = tilt_axis.free[kI + 13] = true;                  // tilt alpha, a
    for (int i = 0; i < kI; ++i) camera.free[i] = all.free[i];                 // intrinsics
    for (int i = 14; i < 20; ++i) camera.free[kI + i] = true;                  // mount
    stages = {pan_axis, tilt_axis, camera};
  }
  const auto t0 = std::chrono::steady_clock::now();
  // The cache outlives the problem that points into it (declared first, destroyed last).
  std::unique_ptr<PoseCache> cache;
  std::unique_ptr<ceres::Problem> owner;
  ceres::Problem* problem = nullptr;
  for (const FreeMask& m : stages)
    if (!SolveStage(intr.data(), head.data(), observations, points, m, options,
                    /*two_stage_loss=*/true, &s, &problem, &owner, &cache))
      return s;
  s.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  s.intrinsics = Intrinsics::FromParams(intr.data(), initial.intrinsics().width,
                                        initial.intrinsics().height);
  s.head.SetParams(head.data());
  s.head.pan_limits = initial.head().pan_limits;
  s.head.tilt_limits = initial.head().tilt_limits;
  s.status = CalibStatus::kSuccess;
  s.message = "ok";
  Evaluate(intr.data(), head.data(), observations, points, options, &s);
  // The covariance of the last stage's free parameters (for the sequential baseline, the camera
  // stage only: earlier stages are frozen and their uncertainty is not propagated).
  FillParameters(intr, head, sequential ? stages.back() : all, &s);
  Uncertainty(problem, intr.data(), head.data(), sequential ? stages.back() : all, options, &s);

  const double outlier_fraction = 1.0 - static_cast<double>(s.num_inliers) / s.num_observations;
  if (outlier_fraction > options.max_outlier_fraction) {
    s.status = CalibStatus::kTooManyOutliers;
    s.message = "camera '" + s.camera_id + "': " + Fmt(100 * outlier_fraction, 3) +
                "% of the observations have residuals above " + Fmt(options.outlier_threshold_px) +
                " px (limit " + Fmt(100 * options.max_outlier_fraction, 3) +
                "%): wrong association, frame coordinates or initial configuration";
    return s;
  }
  if (!sequential && !s.unobservable.empty()) {
    s.status = CalibStatus::kUnobservable;
    std::string list;
    for (const auto& u : s.unobservable) list += "; " + u;
    s.message = "camera '" + s.camera_id + "': the sweep does not determine every parameter" + list;
    return s;
  }
  SanityChecks(initial, options, &s);
  return s;
}

}  // namespace

// ---- Public -----------------------------------------------------------------------------------

int CalibrationFrame::IndexOf(int id) const {
  const auto it = std::find(marker_ids.begin(), marker_ids.end(), id);
  return it == marker_ids.end() ? -1 : static_cast<int>(it - marker_ids.begin());
}

bool CalibrationFrame::IsValid(std::string* why) const {
  auto fail = [&](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  if (static_cast<Eigen::Index>(marker_ids.size()) != points_in_world.rows())
    return fail(std::to_string(marker_ids.size()) + " marker ids for " +
                std::to_string(points_in_world.rows()) + " positions");
  if (marker_ids.empty()) return fail("no markers");
  std::set<int> seen;
  for (size_t i = 0; i < marker_ids.size(); ++i) {
    if (!seen.insert(marker_ids[i]).second)
      return fail("marker id " + std::to_string(marker_ids[i]) + " appears twice");
    if (!points_in_world.row(i).allFinite())
      return fail("marker " + std::to_string(marker_ids[i]) + " has a non-finite position");
  }
  return true;
}

std::string ToString(CalibStatus status) {
  switch (status) {
    case CalibStatus::kSuccess: return "success";
    case CalibStatus::kInvalidInput: return "invalid input";
    case CalibStatus::kTooFewObservations: return "too few observations";
    case CalibStatus::kUnobservable: return "unobservable";
    case CalibStatus::kTooManyOutliers: return "too many outliers";
    case CalibStatus::kNotConverged: return "not converged";
  }
  return "unknown";
}

bool PanTiltCalibrationOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  if (!(loss_scale_px > 0)) return fail("loss_scale_px must be > 0, got " + Fmt(loss_scale_px));
  if (!(coarse_loss_scale_px > 0))
    return fail("coarse_loss_scale_px must be > 0, got " + Fmt(coarse_loss_scale_px));
  if (!(outlier_threshold_px > 0))
    return fail("outlier_threshold_px must be > 0, got " + Fmt(outlier_threshold_px));
  if (!(max_outlier_fraction >= 0 && max_outlier_fraction < 1))
    return fail("max_outlier_fraction must be in [0, 1), got " + Fmt(max_outlier_fraction));
  if (min_observations < 1 || min_orientations < 1 || min_markers < 1)
    return fail("min_observations, min_orientations and min_markers must be >= 1");
  if (!(min_joint_span_rad >= 0)) return fail("min_joint_span_rad must be >= 0");
  if (max_num_iterations < 1) return fail("max_num_iterations must be >= 1");
  if (!(min_relative_singular_value > 0 && min_relative_singular_value < 1))
    return fail("min_relative_singular_value must be in (0, 1)");
  if (!(max_alpha_change_fraction > 0)) return fail("max_alpha_change_fraction must be > 0");
  if (num_threads < 1) return fail("num_threads must be >= 1");
  return true;
}

const std::array<std::string, kNumCameraParams>& CameraParamNames() {
  static const std::array<std::string, kNumCameraParams> names = {
      "intrinsics.alpha", "intrinsics.cx", "intrinsics.cy", "intrinsics.k1", "intrinsics.k2",
      "intrinsics.p1", "intrinsics.p2",
      "head.base.rx", "head.base.ry", "head.base.rz", "head.base.tx", "head.base.ty",
      "head.base.tz",
      "head.pan.theta_offset", "head.pan.alpha", "head.pan.d", "head.pan.a",
      "head.tilt.theta_offset", "head.tilt.alpha", "head.tilt.d", "head.tilt.a",
      "head.mount.rx", "head.mount.ry", "head.mount.rz", "head.mount.tx", "head.mount.ty",
      "head.mount.tz"};
  return names;
}

const std::vector<int>& HeadGaugeFixedIndices() {
  static const std::vector<int> fixed = {6, 7, 8, 9, 10, 12};
  return fixed;
}

namespace {
// Angle-axis of R nearest to `ref` among the two representatives aa and aa (1 - 2 pi / |aa|).
Eigen::Vector3d NearestAngleAxis(const Eigen::Matrix3d& R, const Eigen::Vector3d& ref) {
  const Eigen::Vector3d aa = AngleAxisFromRotation(R);
  const double theta = aa.norm();
  if (theta < 1e-9) return aa;
  const Eigen::Vector3d alt = aa * (1.0 - 2.0 * M_PI / theta);
  return (alt - ref).norm() < (aa - ref).norm() ? alt : aa;
}
}  // namespace

std::array<double, PanTiltHead::kNumParams> CanonicalHeadParams(const double* h) {
  std::array<double, kH> out;
  std::copy(h, h + kH, out.begin());
  // base' = base * RotX(pa) TransX(pa_a) RotZ(ptheta) TransZ(pd)
  const Rigidd base = Rigidd::FromParams(h);
  const Rigidd pan0 = DhTransform<double>(h + 6, 0.0);
  const Rigidd base_c = base * pan0;
  const Eigen::Vector3d base_aa = NearestAngleAxis(base_c.R, Eigen::Vector3d(h[0], h[1], h[2]));
  // mount' = RotZ(ttheta) TransZ(td) * mount
  const double tilt_off[4] = {h[10], 0.0, h[12], 0.0};
  const Rigidd tz = DhTransform<double>(tilt_off, 0.0);
  const Rigidd mount_c = tz * Rigidd::FromParams(h + 14);
  const Eigen::Vector3d mount_aa =
      NearestAngleAxis(mount_c.R, Eigen::Vector3d(h[14], h[15], h[16]));
  for (int k = 0; k < 3; ++k) {
    out[k] = base_aa[k];
    out[3 + k] = base_c.t[k];
    out[14 + k] = mount_aa[k];
    out[17 + k] = mount_c.t[k];
  }
  out[6] = out[7] = out[8] = out[9] = 0.0;
  out[10] = out[12] = 0.0;
  return out;
}

PanTiltHead CanonicalHead(const PanTiltHead& head) {
  PanTiltHead out = head;
  const auto p = CanonicalHeadParams(head.ToParams().data());
  out.SetParams(p.data());
  return out;
}

bool PanTiltCalibrationSummary::IsValid(std::string* why) const {
  auto fail = [&](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  if (status != CalibStatus::kSuccess) return fail(ToString(status) + ": " + message);
  std::string w;
  if (!intrinsics.IsValid(&w)) return fail("estimated intrinsics: " + w);
  if (!head.IsValid(&w)) return fail("estimated head: " + w);
  if (!std::isfinite(rms_px)) return fail("non-finite RMS");
  return true;
}

PanTiltCalibrationSummary CalibratePanTilt(const Camera& initial, const CalibrationFrame& frame,
                                           const std::vector<PanTiltObservation>& observations,
                                           const PanTiltCalibrationOptions& options) {
  return Calibrate(initial, frame, observations, options, /*sequential=*/false);
}

PanTiltCalibrationSummary CalibratePanTiltSequential(
    const Camera& initial, const CalibrationFrame& frame,
    const std::vector<PanTiltObservation>& observations, const PanTiltCalibrationOptions& options) {
  return Calibrate(initial, frame, observations, options, /*sequential=*/true);
}

// ---- Joint refinement ---------------------------------------------------------------------------

bool JointCalibrationSummary::IsValid(std::string* why) const {
  if (status != CalibStatus::kSuccess) {
    if (why) *why = ToString(status) + ": " + message;
    return false;
  }
  for (const auto& c : cameras)
    if (!c.intrinsics.IsValid(why) || !c.head.IsValid(why)) return false;
  return true;
}

JointCalibrationSummary CalibrateJoint(
    const std::vector<Camera>& initial, const CalibrationFrame& frame,
    const std::vector<std::vector<PanTiltObservation>>& observations,
    const JointCalibrationOptions& options) {
  JointCalibrationSummary js;
  js.refined_frame = frame;
  auto fail = [&](CalibStatus st, const std::string& msg) {
    js.status = st;
    js.message = msg;
    return js;
  };
  if (initial.size() != observations.size())
    return fail(CalibStatus::kInvalidInput, std::to_string(initial.size()) + " cameras but " +
                                                std::to_string(observations.size()) +
                                                " observation lists");
  if (initial.empty()) return fail(CalibStatus::kInvalidInput, "no cameras");
  const PanTiltCalibrationOptions& o = options.camera;
  const int nc = static_cast<int>(initial.size());
  std::vector<std::array<double, kI>> intr(nc);
  std::vector<std::array<double, kH>> head(nc);
  std::vector<std::vector<Eigen::Vector3d>> points(nc);
  js.cameras.resize(nc);
  for (int c = 0; c < nc; ++c) {
    PanTiltCalibrationSummary& s = js.cameras[c];
    s.camera_id = initial[c].id();
    s.intrinsics = initial[c].intrinsics();
    s.head = initial[c].head();
    if (!CheckInput(initial[c], frame, observations[c], o, &points[c], &s))
      return fail(s.status, s.message);
    intr[c] = initial[c].intrinsics().ToParams();
    head[c] = CanonicalHeadParams(initial[c].head().ToParams().data());
  }
  // Marker positions as parameters (fixed when marker_prior_sigma_mm <= 0).
  std::vector<std::array<double, 3>> marker(frame.num_markers());
  for (int m = 0; m < frame.num_markers(); ++m)
    for (int k = 0; k < 3; ++k) marker[m][k] = frame.points_in_world(m, k);

  ceres::Problem::Options po;
  po.enable_fast_removal = true;
  ceres::Problem problem(po);
  std::vector<std::vector<ceres::ResidualBlockId>> blocks(nc);
  auto* loss = new ceres::LossFunctionWrapper(new ceres::HuberLoss(o.coarse_loss_scale_px),
                                              ceres::TAKE_OWNERSHIP);
  const FreeMask mask = AllAtOnceMask(o);
  for (int c = 0; c < nc; ++c) {
    for (const PanTiltObservation& ob : observations[c]) {
      const int m = frame.IndexOf(ob.marker_id);
      blocks[c].push_back(problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<ReprojectionFreePointCost, 2, kI, kH, 3>(
              new ReprojectionFreePointCost(ob.pan_rad, ob.tilt_rad, ob.pixel)),
          loss, intr[c].data(), head[c].data(), marker[m].data()));
    }
    ApplyMask(&problem, intr[c].data(), kI, mask, 0);
    ApplyMask(&problem, head[c].data(), kH, mask, kI);
  }
  for (int m = 0; m < frame.num_markers(); ++m) {
    if (!problem.HasParameterBlock(marker[m].data())) continue;
    if (options.marker_prior_sigma_mm > 0) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PointPriorCost, 3, 3>(
                                   new PointPriorCost(frame.points_in_world.row(m).transpose(),
                                                      options.marker_prior_sigma_mm)),
                               nullptr, marker[m].data());
    } else {
      problem.SetParameterBlockConstant(marker[m].data());
    }
  }
  ceres::Solver::Options so;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  so.max_num_iterations = o.max_num_iterations;
  so.function_tolerance = o.function_tolerance;
  so.parameter_tolerance = o.parameter_tolerance;
  so.gradient_tolerance = o.gradient_tolerance;
  so.num_threads = o.num_threads;
  so.logging_type = ceres::SILENT;
  const auto t0 = std::chrono::steady_clock::now();
  for (int stage = 0; stage < 3; ++stage) {
    if (stage == 1) loss->Reset(MakeLoss(o.robust_loss, o.loss_scale_px), ceres::TAKE_OWNERSHIP);
    if (stage == 2) {  // drop the outliers (see SolveStage) and solve once more
      int removed = 0;
      for (int c = 0; c < nc; ++c)
        for (size_t i = 0; i < observations[c].size(); ++i) {
          const PanTiltObservation& ob = observations[c][i];
          const auto& X = marker[frame.IndexOf(ob.marker_id)];
          Eigen::Vector2d r;
          if (!Residual(intr[c].data(), head[c].data(), ob, Eigen::Vector3d(X[0], X[1], X[2]), &r) ||
              r.norm() > o.outlier_threshold_px) {
            problem.RemoveResidualBlock(blocks[c][i]);
            ++removed;
          }
        }
      if (removed == 0) break;
    }
    ceres::Solver::Summary cs;
    ceres::Solve(so, &problem, &cs);
    js.iterations += static_cast<int>(cs.iterations.size()) - 1;
    if (!cs.IsSolutionUsable())
      return fail(CalibStatus::kNotConverged, "joint refinement: Ceres failed: " + cs.message);
  }
  js.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  js.marker_shift_mm.resize(frame.num_markers());
  for (int m = 0; m < frame.num_markers(); ++m) {
    for (int k = 0; k < 3; ++k) js.refined_frame.points_in_world(m, k) = marker[m][k];
    js.marker_shift_mm[m] =
        (js.refined_frame.points_in_world.row(m) - frame.points_in_world.row(m)).norm();
  }
  double sum = 0;
  int n = 0;
  js.status = CalibStatus::kSuccess;
  js.message = "ok";
  for (int c = 0; c < nc; ++c) {
    PanTiltCalibrationSummary& s = js.cameras[c];
    for (size_t i = 0; i < observations[c].size(); ++i)
      points[c][i] = js.refined_frame.points_in_world.row(frame.IndexOf(observations[c][i].marker_id))
                         .transpose();
    s.intrinsics = Intrinsics::FromParams(intr[c].data(), initial[c].intrinsics().width,
                                          initial[c].intrinsics().height);
    s.head.SetParams(head[c].data());
    s.head.pan_limits = initial[c].head().pan_limits;
    s.head.tilt_limits = initial[c].head().tilt_limits;
    s.status = CalibStatus::kSuccess;
    s.message = "ok (joint refinement, no covariance)";
    Evaluate(intr[c].data(), head[c].data(), observations[c], points[c], o, &s);
    FillParameters(intr[c], head[c], mask, &s);
    SanityChecks(initial[c], o, &s);
    for (int i = 0; i < s.residuals_px.rows(); ++i)
      if (s.inlier[i]) {
        sum += s.residuals_px.row(i).squaredNorm();
        n += 2;
      }
    if (s.status != CalibStatus::kSuccess && js.status == CalibStatus::kSuccess) {
      js.status = s.status;
      js.message = "joint refinement: " + s.message;
    }
    const double outlier_fraction = 1.0 - static_cast<double>(s.num_inliers) / s.num_observations;
    if (outlier_fraction > o.max_outlier_fraction && js.status == CalibStatus::kSuccess) {
      js.status = CalibStatus::kTooManyOutliers;
      js.message = "joint refinement: camera '" + s.camera_id + "' has " +
                   Fmt(100 * outlier_fraction, 3) + "% outliers";
    }
  }
  js.rms_px = n ? std::sqrt(sum / n) : NAN;
  return js;
}

}  // namespace ptm

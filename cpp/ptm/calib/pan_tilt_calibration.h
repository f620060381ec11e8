// All-at-once calibration of a pan-tilt camera (Kurihara et al. 2002, appendix) on Ceres.
//
// Model. A camera unit is the intrinsics [alpha cx cy k1 k2 p1 p2] (ptm/geometry/intrinsics.h)
// and the 20-parameter DH head block (ptm/geometry/pan_tilt_head.h):
//   cam_from_world(pan, tilt) = (world_from_base * base_from_pan(pan) * pan_from_tilt(tilt)
//                                * tilt_from_cam)^-1
// Every observation of a calibration-frame marker X (known, mm) at joint angles (pan, tilt) gives
// a reprojection residual in pixels,
//   r = ProjectCamPoint(intr, CamFromWorld(head, pan, tilt) * X) - x_observed,
// differentiated by Ceres autodiff through the templated geometry core. Because each observation
// carries its own joint angles through the explicit chain, observations at any number of
// orientations enter one least-squares problem directly; the paper's "imaginary markers" (back-
// rotating X to a common orientation so that one DLT matrix q fits them all) are not needed.
//
// Gauge. The 20-parameter block is over-parameterised; with a free 6-DOF base (the paper's O_0):
//   * the whole pan link is absorbed by the base: RotX(alpha) TransX(a) RotZ(q + theta) TransZ(d)
//     = [RotX(alpha) TransX(a) RotZ(theta) TransZ(d)] RotZ(q), since RotZ and TransZ commute, so
//     pan.{theta_offset, alpha, d, a} are fixed (the pan encoder offset is the base rotation about
//     the pan axis);
//   * tilt.theta_offset and tilt.d are absorbed by the mount the same way (the tilt encoder offset
//     is the mount rotation about the tilt axis).
// The 14 remaining head parameters (base 6, tilt.alpha, tilt.a, mount 6) are the minimal 2R chain
// (4R + 6 = 14, Hayati/Everett). CanonicalHeadParams() maps any head to this gauge exactly, so
// estimates can be compared with any truth. Fixed entries are held by a ceres::SubsetManifold.
//
// Robustness. Two LM stages: Huber at `coarse_loss_scale_px` (the nominal start may be pixels
// off), then the chosen robust loss at `loss_scale_px` against mis-associated markers.
// Observations whose final residual exceeds `outlier_threshold_px` are reported as outliers and
// excluded from the RMS.
//
// Uncertainty. ceres::Covariance (dense SVD) of the 21 free parameters, scaled by the a-posteriori
// variance factor s0^2 = sum(r^2) / (2 n - p) over inliers, reported as sigma per parameter.
// Observability is judged from the singular values of the column-scaled Jacobian: a direction
// whose relative singular value is below `min_relative_singular_value` is unobservable and the
// parameters taking part in it are named.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ptm/geometry/camera.h"

namespace ptm {

// One marker of the calibration frame seen at one head orientation.
struct PanTiltObservation {
  double pan_rad = 0.0;        // joint angle reported by the pan encoder
  double tilt_rad = 0.0;       // joint angle reported by the tilt encoder
  int64_t timestamp_ns = 0;    // capture time (informational)
  int marker_id = -1;          // id of the marker in the calibration frame
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // observed centroid, px
};

// The calibration frame: markers at known world positions. It defines the world frame.
struct CalibrationFrame {
  std::vector<int> marker_ids;  // one per row of points_in_world, unique
  PointsX3 points_in_world;     // (M, 3) mm

  int num_markers() const { return static_cast<int>(marker_ids.size()); }
  // Row of marker `id`, or -1 when the frame has no such marker.
  int IndexOf(int id) const;
  bool IsValid(std::string* why = nullptr) const;
};

enum class CalibStatus {
  kSuccess,
  kInvalidInput,         // malformed input: unknown marker id, NaN, point behind the camera
  kTooFewObservations,   // fewer observations / orientations / markers than the options require
  kUnobservable,         // the data cannot determine some parameters (named in the message)
  kTooManyOutliers,      // more than max_outlier_fraction of the observations do not fit
  kNotConverged,         // the solver stopped without convergence or the fit fails sanity checks
};
std::string ToString(CalibStatus status);

enum class RobustLoss { kNone, kHuber, kCauchy };

struct PanTiltCalibrationOptions {
  // Robust loss of the final stage, against mis-associated markers.
  RobustLoss robust_loss = RobustLoss::kCauchy;
  // Scale of the final robust loss, px (residuals well below it count fully).
  double loss_scale_px = 1.0;
  // Huber scale of the first stage, px (large: the nominal start can be many pixels off).
  double coarse_loss_scale_px = 20.0;
  // A final residual above this is an outlier (reported, excluded from RMS), px.
  double outlier_threshold_px = 2.0;
  // Fail with kTooManyOutliers when more than this fraction of observations are outliers.
  double max_outlier_fraction = 0.25;
  // Minimum number of observations per camera.
  int min_observations = 40;
  // Minimum number of distinct (pan, tilt) orientations per camera.
  int min_orientations = 6;
  // Minimum number of distinct markers observed per camera.
  int min_markers = 6;
  // Minimum range of the pan and of the tilt joint over the sweep, rad.
  double min_joint_span_rad = 0.05;
  // Estimate radial distortion k1, k2 (else held at the initial values).
  bool estimate_radial_distortion = true;
  // Estimate tangential distortion p1, p2 (else held at the initial values).
  bool estimate_tangential_distortion = true;
  // Levenberg-Marquardt iteration cap per stage.
  int max_num_iterations = 100;
  // Ceres convergence tolerances (relative cost change, relative step, gradient max-norm).
  double function_tolerance = 1e-12;
  double parameter_tolerance = 1e-12;
  double gradient_tolerance = 1e-14;
  // Compute sigma per parameter with ceres::Covariance.
  bool compute_covariance = true;
  // Relative singular value (column-scaled Jacobian) below which a direction is unobservable.
  double min_relative_singular_value = 1e-7;
  // Sigma above which a parameter is reported as unobservable in practice (angles rad, mm, px).
  double max_sigma_rad = 0.02;
  double max_sigma_mm = 50.0;
  double max_sigma_alpha_px = 30.0;
  // Sanity: fail when the focal length moves by more than this fraction of the initial one.
  double max_alpha_change_fraction = 0.3;
  // Threads for residual evaluation.
  int num_threads = 1;
  // Compute the head chain once per orientation for all its markers (same result, faster).
  bool share_orientation_poses = true;

  bool Check(std::string* why = nullptr) const;
};

// A parameter's estimate. Index i < 7: intrinsics [alpha cx cy k1 k2 p1 p2]; then the 20 head
// parameters in the pan_tilt_head.h layout.
struct ParameterEstimate {
  std::string name;    // e.g. "intrinsics.alpha", "head.tilt.a"
  std::string unit;    // "px", "rad", "mm", "" (distortion)
  double value = 0.0;
  double sigma = 0.0;  // standard deviation; 0 for fixed, NaN when not computed
  bool fixed = false;  // held by the gauge or the options
  std::string note;    // why fixed / unobservable
};

constexpr int kNumCameraParams = Intrinsics::kNumParams + PanTiltHead::kNumParams;  // 27

// Names of the 27 parameters in the order above.
const std::array<std::string, kNumCameraParams>& CameraParamNames();

// Head-block indices held fixed by the gauge (pan link, tilt theta_offset and d).
const std::vector<int>& HeadGaugeFixedIndices();

// The head equivalent to `head20` with the pan link the identity and tilt theta_offset = d = 0
// (base and mount absorb them exactly; same cam_from_world for every (pan, tilt)). The angle-axis
// vectors are chosen nearest to those of `head20` (so that values near pi stay comparable).
std::array<double, PanTiltHead::kNumParams> CanonicalHeadParams(const double* head20);
PanTiltHead CanonicalHead(const PanTiltHead& head);

struct PanTiltCalibrationSummary {
  CalibStatus status = CalibStatus::kInvalidInput;
  std::string message;  // what failed and why, or "ok"
  std::string camera_id;

  Intrinsics intrinsics;  // estimate (initial values when the solve did not run)
  PanTiltHead head;       // estimate, in the canonical gauge; joint limits copied from the input
  std::vector<ParameterEstimate> parameters;  // 27, see ParameterEstimate
  Eigen::MatrixXd covariance;                 // 27 x 27 (zero rows/cols for fixed); empty if none
  std::vector<std::string> unobservable;      // parameters the data could not determine, with why
  std::vector<std::string> warnings;          // sanity checks that did not fail the solve

  int num_observations = 0;
  int num_orientations = 0;
  int num_markers = 0;
  int num_inliers = 0;
  int iterations = 0;           // LM iterations over both stages
  double solve_time_s = 0.0;    // wall time of the solve (excluding covariance)
  double initial_rms_px = 0.0;  // per-coordinate RMS at the initial values (all observations)
  double rms_px = 0.0;          // per-coordinate RMS of the inliers at the solution
  double max_residual_px = 0.0; // largest inlier residual norm
  double sigma0_px = 0.0;       // a-posteriori noise estimate used to scale the covariance
  std::vector<double> cost_per_iteration;   // robust cost (0.5 sum rho) after each iteration
  std::vector<double> rms_per_iteration_px; // plain RMS (all observations) after each iteration
  int first_fine_iteration = 0;             // index in the arrays where the fine stage begins
  PointsX2 residuals_px;                    // (N, 2) observed -> predicted, per observation
  std::vector<bool> inlier;                 // per observation

  // True when status is kSuccess and the estimate is finite and valid; otherwise *why says why.
  bool IsValid(std::string* why = nullptr) const;
  Camera ToCamera() const { return Camera(camera_id, intrinsics, head); }
};

// All-at-once calibration of one camera from `initial` (e.g. the nominal configuration).
PanTiltCalibrationSummary CalibratePanTilt(const Camera& initial, const CalibrationFrame& frame,
                                           const std::vector<PanTiltObservation>& observations,
                                           const PanTiltCalibrationOptions& options);

// The sequential baseline the paper rejects: (1) the pan axis (base, 6 DOF) with everything else
// at the initial values, (2) the tilt axis (tilt.alpha, tilt.a) with the base frozen, (3) the
// camera (intrinsics and mount) with both axes frozen. Each stage sees all observations; errors
// of earlier stages are frozen in (the accumulated error the all-at-once method avoids).
PanTiltCalibrationSummary CalibratePanTiltSequential(
    const Camera& initial, const CalibrationFrame& frame,
    const std::vector<PanTiltObservation>& observations, const PanTiltCalibrationOptions& options);

// ---- Multi-camera joint refinement -----------------------------------------------------------

struct JointCalibrationOptions {
  // Options of the per-camera problems (loss, tolerances, thresholds).
  PanTiltCalibrationOptions camera;
  // Prior sigma of the frame's marker coordinates, mm; <= 0 holds the markers fixed. The priors
  // fix the gauge (the frame defines the world) while letting roughly known markers move.
  double marker_prior_sigma_mm = 1.0;
};

struct JointCalibrationSummary {
  CalibStatus status = CalibStatus::kInvalidInput;
  std::string message;
  std::vector<PanTiltCalibrationSummary> cameras;  // per camera (covariance not computed)
  CalibrationFrame refined_frame;                  // marker positions after adjustment
  Eigen::VectorXd marker_shift_mm;                 // |refined - known| per marker
  int iterations = 0;
  double solve_time_s = 0.0;
  double rms_px = 0.0;  // per-coordinate RMS over all cameras' inliers
  bool IsValid(std::string* why = nullptr) const;
};

// Joint refinement of all cameras and (optionally) the marker positions. `initial[i]` is camera
// i's starting point (ideally its single-camera calibration), `observations[i]` its sweep.
JointCalibrationSummary CalibrateJoint(const std::vector<Camera>& initial,
                                       const CalibrationFrame& frame,
                                       const std::vector<std::vector<PanTiltObservation>>& observations,
                                       const JointCalibrationOptions& options);

}  // namespace ptm

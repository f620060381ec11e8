// Internals of the wand calibration (wand_calibration.h) shared by the files of its steps:
// wand_detection.cc (1), wand_initial_poses.cc (2), wand_adjustment.cc (3 and the grade),
// wand_floor_frame.cc (4), wand_bump_check.cc and the two calibrations in wand_calibration.cc.
// Each step exists once and serves the fixed cameras and the pan-tilt heads alike; where they
// differ (the camera block, its gauge and the cost functor) the caller passes it in a
// WandProblem.
#pragma once

#include <array>
#include <chrono>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <ceres/ceres.h>

#include "ptm/calib/wand_calibration.h"

namespace ptm::wand_detail {

inline constexpr int kI = Intrinsics::kNumParams;  // 7

double Seconds(std::chrono::steady_clock::time_point t0);

// Linear interpolation between the order statistics; 0 for no values.
double Percentile(std::vector<double> v, double q);

// Normalised undistorted coordinates of a pixel; false when the undistortion fails.
bool Normalize(const Intrinsics& intr, const Eigen::Vector2d& px, Eigen::Vector2d* xy);

// Image of a world point, px; NaN when it does not project.
Eigen::Vector2d ProjectPx(const FixedCamera& cam, const Eigen::Vector3d& X);

// Pose block [angle-axis, t] of cam_from_world.
std::array<double, 6> PoseParams(const Rigidd& cam_from_world);

// Checks sightings against the cameras and the wand; empty string when fine.
std::string CheckSightings(int num_cameras, const WandModel& wand,
                           const std::vector<WandSighting>& sightings);

// Why a camera cannot start a calibration ("camera ID: ..."); empty when it can.
std::string WhyInvalid(const FixedCamera& camera);
std::string WhyInvalid(const Camera& camera);  // intrinsics and head

// The checks before either calibration: wand, options, at least 2 cameras, each camera, the
// sightings. Empty string when fine, else the kInvalidInput message.
template <typename Cam>
std::string CheckCalibrationInput(const WandModel& wand, const WandCalibrationOptions& options,
                                  const std::vector<Cam>& cameras,
                                  const std::vector<WandSighting>& sightings) {
  std::string why;
  if (!wand.IsValid(&why) || !options.Check(&why)) return why;
  const int C = static_cast<int>(cameras.size());
  if (C < 2) return "wand calibration needs at least 2 cameras, got " + std::to_string(C);
  for (const Cam& c : cameras) {
    why = WhyInvalid(c);
    if (!why.empty()) return why;
  }
  return CheckSightings(C, wand, sightings);
}

// The sightings (indices) of each camera and of each frame.
struct SightingIndex {
  SightingIndex(int num_cameras, const std::vector<WandSighting>& sightings);
  std::vector<std::vector<int>> of_camera;
  std::map<int, std::vector<int>> of_frame;
};

// The kTooFewObservations message for the first camera with fewer than min_sightings sightings
// ("... are needed" followed by `hint`); empty when every camera has enough.
std::string CheckSightingCounts(const std::vector<std::string>& ids,
                                const std::vector<std::vector<int>>& of_camera, int min_sightings,
                                const std::string& hint);

// The camera of sighting i at its exposure (a pan-tilt head at the sighting's encoder angles) as
// a FixedCamera, for triangulation.
using ViewOfSighting = std::function<FixedCamera(int)>;

// The wand poses of the adjustment: one per frame whose wand ends could be triangulated.
struct WandPoses {
  std::vector<int> frames;                    // wave frame indices, increasing
  std::vector<std::array<double, 6>> params;  // [first marker p (mm), unit direction d]
  std::vector<std::vector<int>> sightings;    // the sightings of each frame

  int size() const { return static_cast<int>(frames.size()); }
  // Index of the pose of `frame`, which must be one of `frames`.
  int IndexOf(int frame) const;
};

// ---- Step 2: initial poses (wand_initial_poses.cc) ----------------------------------------------

// Fixed cameras: the reference camera (most shared frames) at the identity and a spanning tree of
// essential-matrix poses scaled by the wand length. Sets (*cameras)[c].cam_from_world and
// *reference; returns kSuccess, or kTooFewObservations / kUnobservable with *message.
CalibStatus PlaceFixedCameras(const std::vector<FixedCamera>& initial,
                              const std::vector<WandSighting>& sightings,
                              const std::map<int, std::vector<int>>& of_frame,
                              const WandModel& wand, int min_shared_frames,
                              std::vector<FixedCamera>* cameras, int* reference,
                              std::string* message);

// Initial wand poses: in every frame seen by two or more cameras both end markers are
// triangulated from all its views, and the wand is laid along them centred on their midpoint. A
// frame whose ends come out closer than 0.2 x the wand length is left out.
WandPoses InitialWandPoses(const std::map<int, std::vector<int>>& of_frame,
                           const std::vector<WandSighting>& sightings, const WandModel& wand,
                           const ViewOfSighting& view);

// ---- Step 3: bundle adjustment (wand_adjustment.cc) ---------------------------------------------

// What differs between the fixed cameras and the pan-tilt heads in the adjustment.
struct WandProblem {
  std::vector<double*> intrinsics;  // per camera, kI parameters
  std::vector<double*> cameras;     // per camera: pose (6) or head block
  // Adds the residual blocks of sighting i against the wand pose block `wand_pose`.
  std::function<void(ceres::Problem*, ceres::LossFunction*, int, double*)> add_residuals;
  // Holds camera c's gauge (reference camera, fixed head entries); called once per camera.
  std::function<void(ceres::Problem*, int)> hold_gauge;
  // Appends the residual norms (px) of sighting i's K markers at the current values, INFINITY
  // for markers that do not project.
  std::function<void(int, std::vector<double>*)> residual_norms;
};

// The outcome of the two stages.
struct Adjustment {
  CalibStatus status = CalibStatus::kSuccess;
  std::string message;
  std::vector<bool> in_adjustment;     // per sighting: its frame has a wand pose
  std::vector<bool> inlier;            // per sighting: kept for the second stage
  std::vector<double> initial_rms_px;  // per camera, at the initial values
  std::vector<double> cost_per_iteration;
  int iterations = 0;
  int first_fine_iteration = 0;
};

// Step 3: Huber at coarse_loss_scale_px; sightings with a marker residual above
// outlier_threshold_px are dropped (kTooManyOutliers, its message ending in `outlier_hint`, when
// more than max_outlier_fraction of them); Huber at loss_scale_px (kNotConverged when its solution
// is unusable). Levenberg-Marquardt, DENSE_SCHUR with the wand poses eliminated first, each wand
// pose on R^3 x S^2. The values are left in the blocks of `problem` and `poses`.
Adjustment AdjustInTwoStages(const WandProblem& problem, WandPoses* poses,
                             const std::vector<WandSighting>& sightings, int num_cameras,
                             const WandCalibrationOptions& options,
                             const std::string& outlier_hint);

// Per-camera quality at the final values; returns the RMS over all inliers. A camera is suspect
// when its RMS is above suspect_rms_factor x the median camera's, when more than a tenth of its
// sightings were dropped, or when fewer than min_kept sightings were kept (0: not checked).
double GradeCameras(const std::vector<std::string>& ids,
                    const std::vector<std::vector<int>>& of_camera, const Adjustment& adjustment,
                    const WandProblem& problem, double suspect_rms_factor, int min_kept,
                    std::vector<WandCameraQuality>* quality);

// The wand length without the constraint: per wand pose, the end markers triangulated
// separately from the inlier views, minus the true length.
struct LengthGrade {
  std::vector<int> frames;
  Eigen::VectorXd error_mm;
  double mean_abs_mm = 0.0;
  double p95_abs_mm = 0.0;
};
LengthGrade GradeWandLength(const WandPoses& poses, const std::vector<WandSighting>& sightings,
                            const std::vector<bool>& inlier, const WandModel& wand,
                            const ViewOfSighting& view);

// Copies the adjustment's counters and the length grade into a summary (either variant).
template <typename Summary>
void CopyStages(const Adjustment& a, Summary* out) {
  out->cost_per_iteration = a.cost_per_iteration;
  out->iterations = a.iterations;
  out->first_fine_iteration = a.first_fine_iteration;
}
template <typename Summary>
void CopyLengthGrade(const LengthGrade& g, Summary* out) {
  out->length_frames = g.frames;
  out->length_error_mm = g.error_mm;
  out->length_error_mean_mm = g.mean_abs_mm;
  out->length_error_p95_mm = g.p95_abs_mm;
}

}  // namespace ptm::wand_detail

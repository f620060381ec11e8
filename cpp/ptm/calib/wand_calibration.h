// Wand calibration of fixed cameras (the everyday calibration of commercial systems): a wand of
// 3 or 5 collinear markers at known spacings is waved through the volume, an L-frame of 3-4
// markers on the floor sets the origin and the axes.
//
// Steps.
//  1. Detection (DetectWand): in one camera's centroids, K points on one line (distance to the
//     line fitted through the two ends <= max_line_distance_px) whose spacing matches the wand.
//     Five markers: the two cross-ratios of (1,2,3,4) and (2,3,4,5) are projective invariants
//     (exact under any pinhole projection); a reversed reading swaps them, so unequal cross-ratios
//     fix the order. Three markers: the affine ratio |12| / |13| (exact for a fronto-parallel
//     wand, a few percent off for a foreshortened one, hence the wider tolerance). A frame with
//     no or more than one match gives no sighting.
//  2. Initial poses (no extrinsics needed): the camera sharing the most frames is the reference;
//     a spanning tree over the cameras (most shared frames first) places each camera from a
//     placed one by the essential matrix of their common wand markers (OpenCV findEssentialMat
//     with RANSAC, recoverPose), scaled so that the triangulated wand has its known length.
//  3. One bundle adjustment (Ceres, Levenberg-Marquardt, Schur on the wand poses) over every
//     camera's intrinsics [alpha cx cy k1 k2 p1 p2], its pose cam_from_world (6) and every wand
//     pose (first marker p, unit direction d on ceres::SphereManifold): marker k is at
//     p + s_k d, s_k the known offsets, so the wand length is a hard constraint and sets the
//     scale. The reference camera's pose is held (gauge: 6 DOF; scale is the wand's). A Huber
//     stage at coarse_loss_scale_px, then sightings with a residual above outlier_threshold_px are
//     dropped and the solve is repeated with Huber at loss_scale_px.
//  4. The floor frame (TriangulateStaticMarkers + AlignFloorFrame): its markers, triangulated
//     with the calibrated cameras, are matched to the known L-frame by their pairwise distances
//     and a rigid transform (Kabsch, no scale: the wand fixed it) maps the calibration frame to
//     the world: origin at the corner, x along the long arm, z up.
//
// Quality (WandCalibrationSummary): per camera RMS and 95th percentile of the residuals, the
// wand length of each frame triangulated *without* the length constraint (end markers separately,
// as OptiTrack grades a wand), and the cameras whose result is suspect.
//
// Bump check (CheckBump): a short new wave against a saved calibration. For each camera, the wand
// markers are triangulated from the other cameras (saved calibration) and the camera's pose is
// re-estimated from them (resection, intrinsics held); the image displacement between the saved
// and re-estimated pose over the wave's markers names a moved camera. Moved cameras are removed
// from the triangulation and the check repeated, so one moved camera does not taint the others.
//
// Files: one per step, each serving the fixed cameras and the pan-tilt heads alike
// (wand_calibration_internal.h): wand_detection.cc (1), wand_initial_poses.cc (2, and
// TriangulatePoint), wand_adjustment.cc (3 and the quality), wand_floor_frame.cc (4),
// wand_bump_check.cc; wand_calibration.cc puts the two calibrations together.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ptm/calib/pan_tilt_calibration.h"
#include "ptm/geometry/camera.h"

namespace ptm {

// The wand: marker positions along its axis, mm, strictly increasing from 0 (3 or 5 markers).
// Gaps must be unequal (3 markers) / the two cross-ratios distinct (5) so the order is readable.
struct WandModel {
  std::vector<double> offsets_mm;

  int num_markers() const { return static_cast<int>(offsets_mm.size()); }
  double length_mm() const { return offsets_mm.empty() ? 0.0 : offsets_mm.back() - offsets_mm.front(); }
  bool IsValid(std::string* why = nullptr) const;
};

struct WandDetectionOptions {
  // Largest distance of an inner marker from the line through the two end markers, px.
  double max_line_distance_px = 1.5;
  // Largest error of the ratio |12|/|13| (3 markers) or of each cross-ratio (5 markers).
  double max_ratio_error = 0.04;
  // Frames with more centroids than this are skipped (search is O(N^3)).
  int max_centroids = 16;

  bool Check(std::string* why = nullptr) const;
};

// The wand's centroids (K, 2) in wand order (offset order), or nullopt when the centroids hold
// no wand or more than one candidate.
std::optional<PointsX2> DetectWand(const PointsX2& centroids, const WandModel& wand,
                                   const WandDetectionOptions& options);

// One camera's view of the wand in one frame of the wave.
struct WandSighting {
  int frame = 0;    // frame index of the wave (wand pose)
  int camera = 0;   // camera index
  PointsX2 pixels;  // (K, 2) markers in wand order, px
  double pan_rad = 0.0;   // head's encoder angles at the exposure (CalibrateWandPanTilt only)
  double tilt_rad = 0.0;
};

// A fixed camera: intrinsics and pose.
struct FixedCamera {
  std::string id;
  Intrinsics intrinsics;
  Rigidd cam_from_world;

  Eigen::Vector3d Center() const { return -(cam_from_world.R.transpose() * cam_from_world.t); }
  // A ptm::Camera with this pose at (pan, tilt) = (0, 0): the head's base is world_from_cam,
  // both links and the mount are the identity.
  Camera ToCamera() const;
};

struct WandCalibrationOptions {
  // Cameras with fewer sightings are not calibrated (status kTooFewObservations).
  int min_sightings = 30;
  // A pair needs this many common frames to give an initial relative pose.
  int min_shared_frames = 15;
  // Huber scale of the first stage, px (the initial poses can be pixels off).
  double coarse_loss_scale_px = 5.0;
  // Huber scale of the final stage, px.
  double loss_scale_px = 1.0;
  // Sightings with a marker residual above this after the first stage are dropped, px.
  double outlier_threshold_px = 2.0;
  // Fail with kTooManyOutliers when more than this fraction of the sightings are dropped.
  double max_outlier_fraction = 0.25;
  // Estimate the focal length and the principal point (else held at the initial values).
  bool estimate_focal_and_center = true;
  // Estimate k1, k2 (else held).
  bool estimate_radial_distortion = true;
  // Estimate p1, p2 (else held).
  bool estimate_tangential_distortion = true;
  // Levenberg-Marquardt iteration cap per stage.
  int max_num_iterations = 100;
  // Ceres relative cost change tolerance.
  double function_tolerance = 1e-10;
  // Threads for residual evaluation and the linear solver.
  int num_threads = 1;
  // Wand-length error in a frame above this is an outlier of the grade (mm); informational.
  double max_length_error_mm = 5.0;
  // A camera whose RMS exceeds this factor times the median camera's is reported as suspect.
  double suspect_rms_factor = 1.5;
  // Called after every LM iteration with (stage 0|1, iteration, cost); may be empty.
  std::function<void(int, int, double)> progress;

  bool Check(std::string* why = nullptr) const;
};

struct WandCameraQuality {
  std::string id;
  int num_sightings = 0;      // sightings used (inliers)
  int num_outliers = 0;       // sightings dropped after the first stage
  double rms_px = 0.0;        // per-coordinate RMS of the residuals
  double p95_px = 0.0;        // 95th percentile of the residual norms
  double initial_rms_px = 0.0;
  bool suspect = false;
  std::string why_suspect;
};

struct WandCalibrationSummary {
  CalibStatus status = CalibStatus::kInvalidInput;
  std::string message;
  std::vector<FixedCamera> cameras;  // in the calibration frame (reference camera's gauge)
  std::vector<WandCameraQuality> quality;
  int reference_camera = -1;
  int num_frames = 0;                 // wand poses in the adjustment
  int iterations = 0;
  double init_time_s = 0.0;
  double solve_time_s = 0.0;
  double rms_px = 0.0;                // over all inliers
  std::vector<double> cost_per_iteration;
  int first_fine_iteration = 0;
  // Per adjusted frame: wand length triangulated without the constraint minus the true one, mm.
  std::vector<int> length_frames;
  Eigen::VectorXd length_error_mm;
  double length_error_mean_mm = 0.0;  // mean |error|
  double length_error_p95_mm = 0.0;   // 95th percentile of |error|
  // Wand poses: first marker (F, 3) mm and unit direction (F, 3), rows as length_frames.
  PointsX3 wand_points;
  PointsX3 wand_directions;

  bool IsValid(std::string* why = nullptr) const;
};

// Calibrates the cameras from the sightings. `initial` gives each camera's id and initial
// intrinsics (nominal values; their poses are not used). Sightings with a camera index outside
// `initial`, a wrong number of markers or non-finite pixels make status kInvalidInput.
WandCalibrationSummary CalibrateWand(const std::vector<FixedCamera>& initial,
                                     const WandModel& wand,
                                     const std::vector<WandSighting>& sightings,
                                     const WandCalibrationOptions& options);

// Linear (DLT) triangulation refined by reweighting to the normalised-plane error; nullopt with
// fewer than two valid views or a point behind a camera.
std::optional<Eigen::Vector3d> TriangulatePoint(const std::vector<const FixedCamera*>& cameras,
                                                const std::vector<Eigen::Vector2d>& pixels);

// Static markers (e.g. the L-frame) from each camera's unordered centroids: every centroid pair of
// two cameras is triangulated and kept when it reprojects within max_px onto a centroid of at
// least min_views cameras; duplicates (within merge_mm) are merged. Rows: (P, 3) mm.
PointsX3 TriangulateStaticMarkers(const std::vector<FixedCamera>& cameras,
                                  const std::vector<PointsX2>& centroids, double max_px = 2.0,
                                  int min_views = 3, double merge_mm = 5.0);

struct FloorAlignment {
  bool ok = false;
  std::string message;
  Rigidd world_from_calib;     // maps the calibration frame to the world
  std::vector<int> assignment; // model marker i <- measured row assignment[i]
  double rms_mm = 0.0;         // fit of the measured markers to the model
};

// Matches measured markers (P >= 3 rows, any order) to the floor frame's model (3-4 markers in
// world coordinates) by their pairwise distances and fits world_from_calib (no scale). Fails
// when no assignment fits within max_rms_mm or it is ambiguous.
FloorAlignment AlignFloorFrame(const PointsX3& model_in_world, const PointsX3& measured,
                               double max_rms_mm = 5.0);

// cam_from_world <- cam_from_world * world_from_calib^-1 for every camera.
void ApplyWorldFrame(const Rigidd& world_from_calib, std::vector<FixedCamera>* cameras);

// ---- Pan-tilt heads moving during the wave ---------------------------------------------------
//
// The same adjustment with each camera a pan-tilt unit whose encoder angles enter every sighting
// as in the all-at-once model (pan_tilt_calibration.h): the residual of wand marker k is
//   ProjectCamPoint(intr, CamFromWorld(head, pan, tilt) * (p + s_k d)) - x_observed
// over every camera's intrinsics (7) and head block (20, the pan link and tilt theta_offset / d
// held by the gauge of HeadGaugeFixedIndices(): 14 free), and every wand pose. The reference
// camera's base (world_from_base) is held too: the 6-DOF world gauge; the wand sets the scale.
// The heads start from `initial` (the configured heads, e.g. the studio YAML: mm / tenth-of-a-
// degree off); the heads must move over the wave (e.g. following the wand) for the chain to be
// observable. One residual block per sighting computes the head chain once for its K markers.

struct PanTiltWandSummary {
  CalibStatus status = CalibStatus::kInvalidInput;
  std::string message;
  std::vector<Camera> cameras;  // intrinsics + head in the canonical gauge (CanonicalHead)
  std::vector<WandCameraQuality> quality;
  int reference_camera = -1;
  int num_frames = 0;
  int iterations = 0;
  double solve_time_s = 0.0;
  double rms_px = 0.0;
  std::vector<double> cost_per_iteration;
  int first_fine_iteration = 0;
  std::vector<int> length_frames;
  Eigen::VectorXd length_error_mm;  // free triangulation of the ends, as for fixed cameras
  double length_error_mean_mm = 0.0;
  double length_error_p95_mm = 0.0;
};

PanTiltWandSummary CalibrateWandPanTilt(const std::vector<Camera>& initial, const WandModel& wand,
                                        const std::vector<WandSighting>& sightings,
                                        const WandCalibrationOptions& options);

// world_from_base <- world_from_calib * world_from_base for every head.
void ApplyWorldFrame(const Rigidd& world_from_calib, std::vector<Camera>* cameras);

struct BumpOptions {
  // A camera whose re-estimated pose moves its image of the wave by more than this is moved, px.
  double max_displacement_px = 0.2;
  // Minimum sightings of a camera to judge it.
  int min_sightings = 10;
  bool Check(std::string* why = nullptr) const;
};

struct BumpCamera {
  std::string id;
  int num_sightings = 0;
  double rms_saved_px = 0.0;      // residual RMS with the saved pose
  double rms_refit_px = 0.0;      // with the re-estimated pose
  double displacement_px = 0.0;   // mean image displacement saved -> re-estimated
  double rotation_deg = 0.0;      // re-estimated rotation change
  double translation_mm = 0.0;    // re-estimated centre change
  bool judged = false;            // enough sightings
  bool moved = false;
};

struct BumpSummary {
  CalibStatus status = CalibStatus::kInvalidInput;
  std::string message;
  std::vector<BumpCamera> cameras;
  std::vector<std::string> moved;  // ids of the cameras judged moved
};

// Compares a new wave (sightings as for CalibrateWand, camera indices into `saved`) with the
// saved calibration.
BumpSummary CheckBump(const std::vector<FixedCamera>& saved, const WandModel& wand,
                      const std::vector<WandSighting>& sightings, const BumpOptions& options);

}  // namespace ptm

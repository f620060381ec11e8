// Simulated calibration sweeps for tests and benchmarks: a calibration frame of markers at known
// positions, a "true" camera that differs from the nominal one by seeded DH / intrinsic errors,
// and the observations of the frame through the true camera at planned orientations with
// Gaussian centroid noise and optional mis-associations.
#pragma once

#include <cstdint>
#include <vector>

#include "ptm/calib/pan_tilt_calibration.h"

namespace ptm {

struct CameraPerturbation {
  // Standard deviation of the angular DH / mount / base errors, rad (0.1 deg).
  double angle_sigma_rad = 0.1 * M_PI / 180.0;
  // Standard deviation of the translational errors, mm.
  double length_sigma_mm = 3.0;
  // Relative standard deviation of the focal length.
  double alpha_sigma_fraction = 0.01;
  // Standard deviation of the principal point, px.
  double principal_point_sigma_px = 4.0;
  // True distortion (the nominal camera has none).
  double k1 = -0.08, k2 = 0.02, p1 = 3e-4, p2 = -2e-4;
};

// The nominal camera with every one of its 27 parameters perturbed (seeded).
Camera PerturbCamera(const Camera& nominal, const CameraPerturbation& perturbation, uint64_t seed);

// `num_markers` markers uniformly in the box [lo, hi] (mm), ids 0..num_markers-1 (seeded).
CalibrationFrame MakeBoxFrame(int num_markers, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                              uint64_t seed);

struct SweepOptions {
  // Number of (pan, tilt) orientations.
  int num_orientations = 50;
  // Orientations are the aim at the frame centroid plus uniform offsets up to this fraction of
  // the horizontal field of view on each axis.
  double offset_fraction_of_fov = 0.3;
  // Gaussian centroid noise per coordinate, px.
  double noise_px = 0.1;
  // Fraction of observations given a wrong (random other) marker id.
  double mis_association_fraction = 0.0;
  // Hold the tilt (or pan) joint at the aim angle (bad-input tests: a one-axis sweep).
  bool pan_only = false;
  bool tilt_only = false;
};

// Observations of the frame's markers that fall in the image of `truth`, at orientations planned
// with `nominal` (the planner does not know the truth).
std::vector<PanTiltObservation> SimulateSweep(const Camera& nominal, const Camera& truth,
                                              const CalibrationFrame& frame,
                                              const SweepOptions& options, uint64_t seed);

// Pointing error at `distance_mm` (4 m), both cameras at joint angles (pan, tilt): the model's
// optical axis is the ray through its principal point (cx, cy); the error is how far that ray
// passes from where the TRUE camera's ray through the same pixel is at `distance_mm` (lateral
// miss, mm). This is what the tracking servo gets wrong when it aims a target onto the axis with
// the model, and it is invariant to the principal point / mount rotation trade-off.
double PointingErrorMm(const Camera& estimate, const Camera& truth, double pan, double tilt,
                       double distance_mm = 4000.0);

// The lateral miss between the two cameras' z axes (each through its own principal point) at
// `distance_mm`: includes the principal-point error (about distance / alpha mm per px), which is
// compensated by the mount rotation for every ray the camera actually measures.
double OpticalAxisErrorMm(const Camera& estimate, const Camera& truth, double pan, double tilt,
                          double distance_mm = 4000.0);

// Distance between the optical centres of two cameras at (pan, tilt), mm.
double CentreErrorMm(const Camera& estimate, const Camera& truth, double pan, double tilt);

}  // namespace ptm

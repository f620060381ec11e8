// Triangulation of one marker from its rays / centroids in several cameras.
//
// Linear least squares (the "midpoint" generalised to n rays): the point minimising the sum of
// weighted squared distances to the rays x = C_i + s d_i (|d_i| = 1),
//   sum_i w_i (I - d_i d_i^T) X = sum_i w_i (I - d_i d_i^T) C_i,
// a 3x3 system that is well conditioned unless all rays are parallel. It is then refined by
// Gauss-Newton on the reprojection error in pixels (Hartley & Zisserman 2004, sec. 12.5),
//   min_X sum_i w_i |pi_i(X) - u_i|^2,   pi_i = distort-and-project of camera i,
// with the analytic Jacobian d_pixel_d_point = alpha * d_distorted_d_normalised * d_normalised_d_cam
// * R_cam_from_world. Three parameters, so each step is a 3x3 solve.
#pragma once

#include <Eigen/Core>

#include "ptm/geometry/intrinsics.h"
#include "ptm/geometry/rotation.h"

namespace ptm {

// One camera's view of the marker, everything the refinement needs.
struct TriangulationView {
  const Rigidd* cam_from_world = nullptr;
  const double* intrinsics = nullptr;  // [alpha cx cy k1 k2 p1 p2]
  Eigen::Vector2d pixel;               // observed, distorted pixel
  double weight = 1.0;                 // 1 / variance scale (e.g. 0.25 for a merged blob)
};

// Pixel of point_in_world and d_pixel_d_point (2x3); false if behind the camera.
bool ProjectWithJacobian(const Rigidd& cam_from_world, const double* intrinsics,
                         const Eigen::Vector3d& point_in_world, Eigen::Vector2d* pixel,
                         Eigen::Matrix<double, 2, 3>* d_pixel_d_point, double* depth_mm);

// Linear least-squares point of n >= 2 rays (centres, unit directions, weights); false when the
// rays are (nearly) parallel.
bool TriangulateRays(int n, const Eigen::Vector3d* centers, const Eigen::Vector3d* directions,
                     const double* weights, Eigen::Vector3d* point);

struct RefineResult {
  bool ok = false;
  int iterations = 0;
  double rms_residual_px = 0.0;  // sqrt(mean of |pi_i(X) - u_i|^2), unweighted
  double rms_residual_mm = 0.0;  // the same residuals scaled by depth / alpha
};

// Gauss-Newton refinement of *point; per-view residuals in residual_px (size n) if non-null.
// Stops when a step is below step_tolerance_mm, or when the next one is predicted below it
// (|step| times 8x the convergence rate 2 |step| / depth + 2 max|r| / alpha; usually after one
// step from the linear point); the final residuals are then the linearised r + J step.
RefineResult RefinePoint(int n, const TriangulationView* views, Eigen::Vector3d* point,
                         double* residual_px = nullptr, int max_iterations = 6,
                         double step_tolerance_mm = 1e-3);

}  // namespace ptm

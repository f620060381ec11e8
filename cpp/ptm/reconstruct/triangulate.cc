#include "ptm/reconstruct/triangulate.h"

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/LU>

namespace ptm {

bool ProjectWithJacobian(const Rigidd& cam_from_world, const double* in,
                         const Eigen::Vector3d& point_in_world, Eigen::Vector2d* pixel,
                         Eigen::Matrix<double, 2, 3>* J, double* depth_mm) {
  const Eigen::Vector3d p = cam_from_world * point_in_world;
  if (!(p.z() > 0)) return false;
  const double iz = 1.0 / p.z();
  const double x = p.x() * iz, y = p.y() * iz;
  const double k1 = in[3], k2 = in[4], p1 = in[5], p2 = in[6];
  const double x2 = x * x, y2 = y * y, xy = x * y, r2 = x2 + y2;
  const double radial = 1 + k1 * r2 + k2 * r2 * r2;
  const double xd = x * radial + 2 * p1 * xy + p2 * (r2 + 2 * x2);
  const double yd = y * radial + p1 * (r2 + 2 * y2) + 2 * p2 * xy;
  (*pixel) << in[0] * xd + in[1], in[0] * yd + in[2];
  if (depth_mm) *depth_mm = p.z();
  if (J) {
    const double dr = 2 * k1 + 4 * k2 * r2;  // d radial / dx = dr * x
    const double a00 = radial + x * dr * x + 2 * p1 * y + 6 * p2 * x;
    const double a01 = x * dr * y + 2 * p1 * x + 2 * p2 * y;
    const double a10 = y * dr * x + 2 * p1 * x + 2 * p2 * y;
    const double a11 = radial + y * dr * y + 6 * p1 * y + 2 * p2 * x;
    // d(x, y)/d(p) = [[iz, 0, -x iz], [0, iz, -y iz]]
    Eigen::Matrix<double, 2, 3> dn;
    dn << in[0] * iz * a00, in[0] * iz * a01, -in[0] * iz * (a00 * x + a01 * y),  //
        in[0] * iz * a10, in[0] * iz * a11, -in[0] * iz * (a10 * x + a11 * y);
    *J = dn * cam_from_world.R;
  }
  return true;
}

bool TriangulateRays(int n, const Eigen::Vector3d* c, const Eigen::Vector3d* d, const double* w,
                     Eigen::Vector3d* point) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (int i = 0; i < n; ++i) {
    const double wi = w ? w[i] : 1.0;
    const Eigen::Matrix3d P = wi * (Eigen::Matrix3d::Identity() - d[i] * d[i].transpose());
    A += P;
    b += P * c[i];
  }
  // Rays nearly parallel: the smallest eigenvalue of A ~ sum w sin^2(angle) vanishes.
  const double det = A.determinant();
  const double tr = A.trace();
  if (!(std::abs(det) > 1e-12 * tr * tr * tr)) return false;
  *point = A.inverse() * b;
  return point->allFinite();
}

RefineResult RefinePoint(int n, const TriangulationView* v, Eigen::Vector3d* X, double* residual_px,
                         int max_iterations, double step_tolerance_mm) {
  RefineResult res;
  Eigen::Vector2d px;
  Eigen::Matrix<double, 2, 3> J;
  // Residuals, Jacobians and depths of the last linearisation; when the last step is below the
  // tolerance, the residuals at the new point are r + J step (exact to second order in the
  // step, ~1e-8 px at the tolerance), which saves a projection pass.
  constexpr int kMaxN = 64;
  Eigen::Vector2d r_last[kMaxN];
  Eigen::Matrix<double, 2, 3> J_last[kMaxN];
  double depth_last[kMaxN];
  const bool keep = n <= kMaxN;
  bool linearised = false;
  Eigen::Vector3d last_step = Eigen::Vector3d::Zero();
  for (int it = 0; it < max_iterations; ++it) {
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) {
      double depth;
      if (!ProjectWithJacobian(*v[i].cam_from_world, v[i].intrinsics, *X, &px, &J, &depth)) {
        return res;  // behind a camera: not a valid point
      }
      const Eigen::Vector2d r = px - v[i].pixel;
      H.noalias() += v[i].weight * J.transpose() * J;
      g.noalias() += v[i].weight * J.transpose() * r;
      if (keep) {
        r_last[i] = r;
        J_last[i] = J;
        depth_last[i] = depth;
      }
    }
    const Eigen::Vector3d step = H.ldlt().solve(-g);
    if (!step.allFinite()) return res;
    *X += step;
    res.iterations = it + 1;
    last_step = step;
    linearised = keep && step.norm() < step_tolerance_mm;
    if (step.norm() < step_tolerance_mm) break;
  }
  double s2 = 0, s2mm = 0;
  for (int i = 0; i < n; ++i) {
    double e, depth;
    if (linearised) {
      e = (r_last[i] + J_last[i] * last_step).norm();
      depth = depth_last[i];
    } else {
      if (!ProjectWithJacobian(*v[i].cam_from_world, v[i].intrinsics, *X, &px, nullptr, &depth))
        return res;
      e = (px - v[i].pixel).norm();
    }
    if (residual_px) residual_px[i] = e;
    s2 += e * e;
    const double emm = e * depth / v[i].intrinsics[0];
    s2mm += emm * emm;
  }
  res.ok = X->allFinite();
  res.rms_residual_px = std::sqrt(s2 / n);
  res.rms_residual_mm = std::sqrt(s2mm / n);
  return res;
}

}  // namespace ptm

#include "ptm/label/rigid_fit.h"

#include <cmath>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

namespace ptm::label {

// Kabsch without an SVD: eigen-decompose M = H^T H = V diag(sigma^2) V^T in closed form
// (Eigen's computeDirect), take u_i = H v_i / sigma_i for the two largest singular values and
// complete both frames right-handed (v3 = v1 x v2, u3 = u1 x u2). R = sum u_i v_i^T is then the
// proper rotation maximising tr(R^T H), i.e. U diag(1, 1, det) V^T, and it stays well defined
// for planar point sets (rank-2 H, e.g. three markers).
double FitRigid(const Eigen::Vector3d* part, const Eigen::Vector3d* world, int n, RigidTransform* world_from_part) {
  Eigen::Vector3d cp = Eigen::Vector3d::Zero(), cw = Eigen::Vector3d::Zero();
  for (int k = 0; k < n; ++k) {
    cp += part[k];
    cw += world[k];
  }
  cp /= n;
  cw /= n;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();  // sum (world - cw)(part - cp)^T
  for (int k = 0; k < n; ++k) h.noalias() += (world[k] - cw) * (part[k] - cp).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(h.transpose() * h);  // eigenvalues ascending
  Eigen::Vector3d v1 = eig.eigenvectors().col(2), v2 = eig.eigenvectors().col(1);
  v2 = (v2 - v2.dot(v1) * v1).normalized();
  Eigen::Vector3d u1 = (h * v1).normalized();
  Eigen::Vector3d u2 = h * v2;
  u2 = (u2 - u2.dot(u1) * u1);
  if (u2.squaredNorm() < 1e-24) {
    // Degenerate (collinear points): any u2 orthogonal to u1.
    u2 = u1.unitOrthogonal();
  }
  u2.normalize();
  const Eigen::Matrix3d r = u1 * v1.transpose() + u2 * v2.transpose() + u1.cross(u2) * v1.cross(v2).transpose();
  world_from_part->rotation = r;
  world_from_part->translation = cw - r * cp;
  double sum = 0.0;
  for (int k = 0; k < n; ++k) sum += (r * part[k] + world_from_part->translation - world[k]).squaredNorm();
  return std::sqrt(sum / n);
}

Eigen::Vector3d TriangleCoefficients(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                                     const Eigen::Vector3d& x) {
  const Eigen::Vector3d p = b - a, q = c - a;
  Eigen::Matrix3d m;
  m.col(0) = p;
  m.col(1) = q;
  m.col(2) = p.cross(q);
  return m.fullPivLu().solve(x - a);
}

}  // namespace ptm::label

#include "ptm/label/rigid_fit.h"

#include <cmath>

#include <Eigen/Dense>
#include <Eigen/SVD>

namespace ptm::label {

double FitRigid(const Eigen::Vector3d* part, const Eigen::Vector3d* world, int n, RigidTransform* world_from_part) {
  Eigen::Vector3d cp = Eigen::Vector3d::Zero(), cw = Eigen::Vector3d::Zero();
  for (int k = 0; k < n; ++k) {
    cp += part[k];
    cw += world[k];
  }
  cp /= n;
  cw /= n;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();  // cross-covariance sum (world)(part)^T
  for (int k = 0; k < n; ++k) h.noalias() += (world[k] - cw) * (part[k] - cp).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) d(2, 2) = -1.0;
  const Eigen::Matrix3d r = svd.matrixU() * d * svd.matrixV().transpose();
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

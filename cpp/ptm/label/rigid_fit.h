// Least-squares rigid registration (Kabsch / Procrustes without scale) and the paper's
// triangle-frame coefficients (Kurihara et al. 2002, eqs. 1-2).
#pragma once

#include <Eigen/Dense>

namespace ptm::label {

// world_from_part as a rotation and translation: x_world = rotation * x_part + translation.
struct RigidTransform {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const { return rotation * x + translation; }
};

// Minimises sum_k |world_k - (R part_k + t)|^2 over proper rotations R (det = +1).
// part, world: n >= 3 points each (pointers to n Vector3d). Returns the RMS residual, mm.
// Quaternion (QCP) solver; falls back to FitRigidEigen() when the rotation is undetermined.
double FitRigid(const Eigen::Vector3d* part, const Eigen::Vector3d* world, int n, RigidTransform* world_from_part);
// The same minimiser by a closed-form 3x3 eigen-decomposition (the fallback, and the test's reference).
double FitRigidEigen(const Eigen::Vector3d* part, const Eigen::Vector3d* world, int n, RigidTransform* world_from_part);

// Eq. 2: coefficients (s, t, u) with r = s p + t q + u (p x q), for p = b - a, q = c - a,
// r = x - a. Requires a, b, c not collinear.
Eigen::Vector3d TriangleCoefficients(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                                     const Eigen::Vector3d& x);

// Eq. 1: the point a + s p + t q + u (p x q).
inline Eigen::Vector3d FromTriangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                                    const Eigen::Vector3d& stu) {
  const Eigen::Vector3d p = b - a, q = c - a;
  return a + stu(0) * p + stu(1) * q + stu(2) * p.cross(q);
}

}  // namespace ptm::label

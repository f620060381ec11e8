#include "ptm/label/rigid_fit.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

namespace ptm::label {

namespace {

void Centroids(const Eigen::Vector3d* part, const Eigen::Vector3d* world, int n, Eigen::Vector3d* cp,
               Eigen::Vector3d* cw) {
  cp->setZero();
  cw->setZero();
  for (int k = 0; k < n; ++k) {
    *cp += part[k];
    *cw += world[k];
  }
  *cp /= n;
  *cw /= n;
}

// The pose with rotation r mapping centroid cp onto cw; returns the RMS residual.
double SetPose(const Eigen::Matrix3d& r, const Eigen::Vector3d& cp, const Eigen::Vector3d& cw,
               const Eigen::Vector3d* part, const Eigen::Vector3d* world, int n, RigidTransform* world_from_part) {
  world_from_part->rotation = r;
  world_from_part->translation = cw - r * cp;
  double sum = 0.0;
  for (int k = 0; k < n; ++k) sum += (r * part[k] + world_from_part->translation - world[k]).squaredNorm();
  return std::sqrt(sum / n);
}

}  // namespace

// Kabsch without an SVD: eigen-decompose M = H^T H = V diag(sigma^2) V^T in closed form
// (Eigen's computeDirect), take u_i = H v_i / sigma_i for the two largest singular values and
// complete both frames right-handed (v3 = v1 x v2, u3 = u1 x u2). R = sum u_i v_i^T is then the
// proper rotation maximising tr(R^T H), i.e. U diag(1, 1, det) V^T, and it stays well defined
// for planar point sets (rank-2 H, e.g. three markers).
double FitRigidEigen(const Eigen::Vector3d* part, const Eigen::Vector3d* world, int n, RigidTransform* world_from_part) {
  Eigen::Vector3d cp, cw;
  Centroids(part, world, n, &cp, &cw);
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
  return SetPose(r, cp, cw, part, world, n, world_from_part);
}

namespace {

double Det3(double a, double b, double c, double d, double e, double f, double g, double h, double i) {
  return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g);
}

}  // namespace

// Horn's quaternion form of the same problem, solved by QCP (Theobald 2005): the optimal unit
// quaternion is the eigenvector of the largest eigenvalue of the 4x4 key matrix K built from
// S = sum (part - cp)(world - cw)^T. That eigenvalue is the largest root of the traceless
// quartic det(K - l I) = l^4 + c2 l^2 + c1 l + c0, found by Newton from the upper bound
// (G_part + G_world) / 2 (monotone from above); the eigenvector is the largest column of the
// adjugate of K - l I. No trigonometry and no iterative 3x3 eigen-solve: about a third of the
// closed-form cost. When the largest root is (nearly) double (collinear points, where the
// rotation about the line is undetermined) the adjugate vanishes and FitRigidEigen() decides.
double FitRigid(const Eigen::Vector3d* part, const Eigen::Vector3d* world, int n, RigidTransform* world_from_part) {
  Eigen::Vector3d cp, cw;
  Centroids(part, world, n, &cp, &cw);
  double sxx = 0, sxy = 0, sxz = 0, syx = 0, syy = 0, syz = 0, szx = 0, szy = 0, szz = 0, g = 0;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d a = part[k] - cp, b = world[k] - cw;
    sxx += a(0) * b(0), sxy += a(0) * b(1), sxz += a(0) * b(2);
    syx += a(1) * b(0), syy += a(1) * b(1), syz += a(1) * b(2);
    szx += a(2) * b(0), szy += a(2) * b(1), szz += a(2) * b(2);
    g += a.squaredNorm() + b.squaredNorm();
  }
  // Key matrix K (symmetric, traceless).
  const double k00 = sxx + syy + szz, k01 = syz - szy, k02 = szx - sxz, k03 = sxy - syx;
  const double k11 = sxx - syy - szz, k12 = sxy + syx, k13 = szx + sxz;
  const double k22 = -sxx + syy - szz, k23 = syz + szy;
  const double k33 = -sxx - syy + szz;
  const double c2 = -2.0 * (sxx * sxx + sxy * sxy + sxz * sxz + syx * syx + syy * syy + syz * syz + szx * szx +
                            szy * szy + szz * szz);
  const double c1 = -8.0 * Det3(sxx, sxy, sxz, syx, syy, syz, szx, szy, szz);
  // c0 = det K by cofactors along the first row.
  const double c0 = k00 * Det3(k11, k12, k13, k12, k22, k23, k13, k23, k33) -
                    k01 * Det3(k01, k12, k13, k02, k22, k23, k03, k23, k33) +
                    k02 * Det3(k01, k11, k13, k02, k12, k23, k03, k13, k33) -
                    k03 * Det3(k01, k11, k12, k02, k12, k22, k03, k13, k23);
  double l = 0.5 * g;
  for (int it = 0; it < 50; ++it) {
    const double l2 = l * l;
    const double p = (l2 + c2) * l2 + c1 * l + c0;
    const double dp = 4.0 * l2 * l + 2.0 * c2 * l + c1;
    if (dp == 0.0) break;
    const double step = p / dp;
    l -= step;
    if (std::abs(step) <= 1e-13 * std::abs(l) + 1e-300) break;
  }
  // A = K - l I has rank 3 at the root: adj(A) = prod_k (l_k - l) q q^T (k over the other three
  // eigenvalues), so its diagonal is that product times q_j^2 and its largest diagonal entry
  // picks the best-conditioned column (|q_j| >= 1/2). Cofactor C_ij = (-1)^(i+j) minor_ij.
  const double a[4][4] = {{k00 - l, k01, k02, k03}, {k01, k11 - l, k12, k13}, {k02, k12, k22 - l, k23}, {k03, k13, k23, k33 - l}};
  auto minor = [&a](int i, int j) {
    int r[3], c[3];
    for (int x = 0, y = 0; x < 4; ++x)
      if (x != i) r[y++] = x;
    for (int x = 0, y = 0; x < 4; ++x)
      if (x != j) c[y++] = x;
    return Det3(a[r[0]][c[0]], a[r[0]][c[1]], a[r[0]][c[2]], a[r[1]][c[0]], a[r[1]][c[1]], a[r[1]][c[2]],
                a[r[2]][c[0]], a[r[2]][c[1]], a[r[2]][c[2]]);
  };
  int jbest = 0;
  double dbest = -1.0, trace = 0.0;
  for (int j = 0; j < 4; ++j) {
    const double d = minor(j, j);
    trace += d;
    if (std::abs(d) > dbest) {
      dbest = std::abs(d);
      jbest = j;
    }
  }
  double best[4];
  for (int i = 0; i < 4; ++i) best[i] = (i + jbest) % 2 ? -minor(i, jbest) : minor(i, jbest);
  const double best_norm = best[0] * best[0] + best[1] * best[1] + best[2] * best[2] + best[3] * best[3];
  // The product of the eigenvalue gaps (the trace of adj) against l^3: a tiny one means a
  // (near) double root.
  const double scale = std::max(std::abs(l * l * l), 1e-300);
  if (!(std::abs(trace) > 1e-8 * scale) || !(best_norm > 0.0) || !std::isfinite(best_norm))
    return FitRigidEigen(part, world, n, world_from_part);
  const double inv = 1.0 / std::sqrt(best_norm);
  const double q0 = best[0] * inv, qx = best[1] * inv, qy = best[2] * inv, qz = best[3] * inv;
  Eigen::Matrix3d r;
  r << q0 * q0 + qx * qx - qy * qy - qz * qz, 2 * (qx * qy - q0 * qz), 2 * (qx * qz + q0 * qy),
      2 * (qy * qx + q0 * qz), q0 * q0 - qx * qx + qy * qy - qz * qz, 2 * (qy * qz - q0 * qx),
      2 * (qz * qx - q0 * qy), 2 * (qz * qy + q0 * qx), q0 * q0 - qx * qx - qy * qy + qz * qz;
  return SetPose(r, cp, cw, part, world, n, world_from_part);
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

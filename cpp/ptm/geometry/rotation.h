// Rotations and rigid transforms, templated on the scalar so that Ceres Jets pass through.
//
// Conventions (docs/conventions.md): a transform named `b_from_a` maps coordinates of a point in
// frame a to frame b: point_in_b = b_from_a * point_in_a; transforms compose left to right,
// cam_from_world = cam_from_tilt * tilt_from_pan * pan_from_base * base_from_world. Rotations are
// stored as angle-axis vectors (radians); angles are radians, lengths millimetres.
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace ptm {

template <typename T>
using Mat3 = Eigen::Matrix<T, 3, 3>;
template <typename T>
using Vec3 = Eigen::Matrix<T, 3, 1>;

// Rotation matrix of the angle-axis vector aa (|aa| = angle in radians), Rodrigues' formula with
// the first-order expansion near zero so that derivatives stay exact at the identity.
template <typename T>
Mat3<T> RotationFromAngleAxis(const T* aa) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T theta2 = aa[0] * aa[0] + aa[1] * aa[1] + aa[2] * aa[2];
  Mat3<T> R;
  if (theta2 > T(1e-24)) {
    const T theta = sqrt(theta2);
    const T wx = aa[0] / theta, wy = aa[1] / theta, wz = aa[2] / theta;
    const T c = cos(theta), s = sin(theta), one_c = T(1) - c;
    R << c + wx * wx * one_c, wx * wy * one_c - wz * s, wy * s + wx * wz * one_c,  //
        wz * s + wx * wy * one_c, c + wy * wy * one_c, -wx * s + wy * wz * one_c,   //
        -wy * s + wx * wz * one_c, wx * s + wy * wz * one_c, c + wz * wz * one_c;
  } else {
    R << T(1), -aa[2], aa[1],  //
        aa[2], T(1), -aa[0],   //
        -aa[1], aa[0], T(1);
  }
  return R;
}

// Elementary rotations about the coordinate axes.
template <typename T>
Mat3<T> RotX(const T& a) {
  using std::cos;
  using std::sin;
  Mat3<T> R;
  R << T(1), T(0), T(0), T(0), cos(a), -sin(a), T(0), sin(a), cos(a);
  return R;
}
template <typename T>
Mat3<T> RotZ(const T& a) {
  using std::cos;
  using std::sin;
  Mat3<T> R;
  R << cos(a), -sin(a), T(0), sin(a), cos(a), T(0), T(0), T(0), T(1);
  return R;
}

// A rigid transform b_from_a as rotation + translation (point_in_b = R * point_in_a + t).
template <typename T>
struct Rigid {
  Mat3<T> R = Mat3<T>::Identity();
  Vec3<T> t = Vec3<T>::Zero();

  Vec3<T> operator*(const Vec3<T>& p) const { return R * p + t; }
  Rigid operator*(const Rigid& o) const { return Rigid{R * o.R, R * o.t + t}; }
  Rigid Inverse() const {
    Rigid inv;
    inv.R = R.transpose();
    inv.t = -(inv.R * t);
    return inv;
  }
  // From a 6-vector [rx ry rz tx ty tz] (angle-axis, mm).
  static Rigid FromParams(const T* p) {
    Rigid r;
    r.R = RotationFromAngleAxis(p);
    r.t = Vec3<T>(p[3], p[4], p[5]);
    return r;
  }
};

using Rigidd = Rigid<double>;

// Angle-axis vector of a rotation matrix (double only; used to write parameters back).
inline Eigen::Vector3d AngleAxisFromRotation(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

}  // namespace ptm

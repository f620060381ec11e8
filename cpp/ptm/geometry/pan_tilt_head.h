// The pan-tilt head as the reference design's Denavit-Hartenberg chain (Kurihara et al. 2002,
// appendix, eq. 3):   O_w --(6 DOF)--> O_0 --(pan joint)--> O_1 --(tilt joint)--> O_2 --(6 DOF)--> O_c
//
//   world_from_cam(pan, tilt) = world_from_base * base_from_pan(pan) * pan_from_tilt(tilt)
//                               * tilt_from_cam
//
// Each joint link uses Craig's (modified) DH convention, the book the paper cites [8]:
//   prev_from_link(q) = RotX(alpha) * TransX(a) * RotZ(q + theta_offset) * TransZ(d)
// so the joint turns about the z axis of its own frame, and theta_offset is the encoder offset
// (the joint angle the encoder reports as zero). O_0 (`world_from_base`) is a free 6-DOF frame whose
// z axis is the pan axis: the paper introduces it because the pan and world z axes nearly coincide,
// which would make a DH link from O_w directly degenerate (a, d undetermined); with O_0 free the
// pan link itself is nominally the identity and no parameter is degenerate.
//
// Parameter block (20 doubles, the layout calibration optimises):
//   [0..5]   world_from_base  (angle-axis rx ry rz, translation tx ty tz in mm)
//   [6..9]   pan link         (theta_offset, alpha, d, a)
//   [10..13] tilt link        (theta_offset, alpha, d, a)
//   [14..19] tilt_from_cam    (angle-axis, translation mm)
// The camera frame is OpenCV's: x right, y down, z along the optical axis.
#pragma once

#include <array>
#include <string>

#include "ptm/geometry/rotation.h"

namespace ptm {

struct DhLink {
  double theta_offset = 0.0;  // rad, added to the joint angle (encoder offset)
  double alpha = 0.0;         // rad, twist about the previous x axis
  double d = 0.0;             // mm, offset along the joint (z) axis
  double a = 0.0;             // mm, offset along the previous x axis
};

struct JointLimits {
  double min = -M_PI;  // rad
  double max = M_PI;   // rad
  bool Contains(double q) const { return q >= min && q <= max; }
};

// prev_from_link(q) for one DH link with parameters p = [theta_offset alpha d a].
template <typename T>
Rigid<T> DhTransform(const T* p, const T& q) {
  Rigid<T> r;
  const Mat3<T> Rx = RotX(p[1]);
  r.R = Rx * RotZ<T>(q + p[0]);
  // t = Rx * (a, 0, 0) + Rx * Rz * (0, 0, d) ; Rz leaves z unchanged.
  r.t = Rx * Vec3<T>(p[3], T(0), p[2]);
  return r;
}

// cam_from_world for the 20-parameter head block at joint angles (pan, tilt).
template <typename T>
Rigid<T> CamFromWorld(const T* head, const T& pan, const T& tilt) {
  const Rigid<T> world_from_cam = Rigid<T>::FromParams(head) * DhTransform(head + 6, pan) *
                                  DhTransform(head + 10, tilt) * Rigid<T>::FromParams(head + 14);
  return world_from_cam.Inverse();
}

class PanTiltHead {
 public:
  static constexpr int kNumParams = 20;

  Eigen::Vector3d base_rotation = Eigen::Vector3d::Zero();     // world_from_base, angle-axis
  Eigen::Vector3d base_translation = Eigen::Vector3d::Zero();  // world_from_base, mm
  DhLink pan;
  DhLink tilt;
  Eigen::Vector3d mount_rotation = Eigen::Vector3d::Zero();     // tilt_from_cam, angle-axis
  Eigen::Vector3d mount_translation = Eigen::Vector3d::Zero();  // tilt_from_cam, mm
  JointLimits pan_limits;
  JointLimits tilt_limits;

  std::array<double, kNumParams> ToParams() const;
  void SetParams(const double* p);

  Rigidd WorldFromCam(double pan_rad, double tilt_rad) const;
  Rigidd CamFromWorld(double pan_rad, double tilt_rad) const { return WorldFromCam(pan_rad, tilt_rad).Inverse(); }

  // A head whose base sits at `position` (mm) with the pan axis along -z of the world (hanging
  // from the ceiling), the tilt axis horizontal, and the camera looking along the base's x axis at
  // (pan, tilt) = (0, 0): tilt > 0 looks down. `yaw` turns the base about the world z axis.
  static PanTiltHead CeilingMounted(const Eigen::Vector3d& position, double yaw_rad);

  bool IsValid(std::string* why = nullptr) const;
};

struct AimResult {
  bool ok = false;
  double pan = 0.0;           // rad
  double tilt = 0.0;          // rad
  double error_rad = 0.0;     // angle between the optical axis and the target direction
  int iterations = 0;
  std::string why;            // reason when !ok (unreachable, behind, not converged)
};

// Inverse pointing: the (pan, tilt) within the joint limits that puts `target_in_world` on the
// optical axis (in front of the camera). Closed form when the camera's optical centre lies on both
// joint axes and the optical axis is perpendicular to the tilt axis (the ideal head), used as the
// seed; Newton's method on the two angular errors refines it for any real head (offset axes,
// tilted mount). Among the solutions within the limits, the one nearest (pan_hint, tilt_hint) wins.
AimResult AimAt(const PanTiltHead& head, const Eigen::Vector3d& target_in_world,
                double pan_hint = 0.0, double tilt_hint = 0.0, double tolerance_rad = 1e-12);

}  // namespace ptm

#include "ptm/geometry/pan_tilt_head.h"

#include <cmath>
#include <limits>

namespace ptm {

std::array<double, PanTiltHead::kNumParams> PanTiltHead::ToParams() const {
  return {base_rotation.x(),     base_rotation.y(),     base_rotation.z(),     base_translation.x(),
          base_translation.y(),  base_translation.z(),  pan.theta_offset,      pan.alpha,
          pan.d,                 pan.a,                 tilt.theta_offset,     tilt.alpha,
          tilt.d,                tilt.a,                mount_rotation.x(),    mount_rotation.y(),
          mount_rotation.z(),    mount_translation.x(), mount_translation.y(), mount_translation.z()};
}

void PanTiltHead::SetParams(const double* p) {
  base_rotation = Eigen::Vector3d(p[0], p[1], p[2]);
  base_translation = Eigen::Vector3d(p[3], p[4], p[5]);
  pan = DhLink{p[6], p[7], p[8], p[9]};
  tilt = DhLink{p[10], p[11], p[12], p[13]};
  mount_rotation = Eigen::Vector3d(p[14], p[15], p[16]);
  mount_translation = Eigen::Vector3d(p[17], p[18], p[19]);
}

Rigidd PanTiltHead::WorldFromCam(double pan_rad, double tilt_rad) const {
  const auto p = ToParams();
  return ptm::CamFromWorld(p.data(), pan_rad, tilt_rad).Inverse();
}

PanTiltHead PanTiltHead::CeilingMounted(const Eigen::Vector3d& position, double yaw_rad) {
  PanTiltHead h;
  // Base frame: x = yaw direction (horizontal), z = down (pan axis, hanging), y = z cross x.
  Eigen::Matrix3d R;
  const Eigen::Vector3d x(std::cos(yaw_rad), std::sin(yaw_rad), 0.0);
  const Eigen::Vector3d z(0, 0, -1);
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  h.base_rotation = AngleAxisFromRotation(R);
  h.base_translation = position;
  // Pan link: identity (the base frame's z is the pan axis, pointing down). Tilt link:
  // alpha = +90 deg turns the joint axis to the horizontal, tilt z = -(pan y), so a positive tilt
  // pitches the optical axis from the pan frame's x towards its z (down).
  h.pan = DhLink{0, 0, 0, 0};
  h.tilt = DhLink{0, M_PI / 2, 0, 0};
  // At (0, 0) the optical axis (camera z) is the pan frame's x and the image's down (camera y)
  // is the pan axis (world down).
  const Eigen::Matrix3d pan_from_tilt = RotX(M_PI / 2);
  Eigen::Matrix3d pan_from_cam;
  pan_from_cam.col(2) = Eigen::Vector3d(1, 0, 0);
  pan_from_cam.col(1) = Eigen::Vector3d(0, 0, 1);
  pan_from_cam.col(0) = pan_from_cam.col(1).cross(pan_from_cam.col(2));
  const Eigen::Matrix3d tilt_from_cam = pan_from_tilt.transpose() * pan_from_cam;
  h.mount_rotation = AngleAxisFromRotation(tilt_from_cam);
  h.mount_translation.setZero();
  h.pan_limits = JointLimits{-M_PI, M_PI};
  h.tilt_limits = JointLimits{-M_PI / 6, M_PI / 2};
  return h;
}

bool PanTiltHead::IsValid(std::string* why) const {
  auto fail = [&](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  for (double v : ToParams())
    if (!std::isfinite(v)) return fail("head parameters contain a non-finite value");
  if (!(pan_limits.min < pan_limits.max)) return fail("pan joint limits reversed (min >= max)");
  if (!(tilt_limits.min < tilt_limits.max)) return fail("tilt joint limits reversed (min >= max)");
  return true;
}

namespace {

// Angular errors of the target from the optical axis, as (atan2(x, z), atan2(y, z)) of the target
// in the camera frame; both zero (with z > 0) when the target is on the axis.
Eigen::Vector2d AxisError(const std::array<double, 20>& p, double pan, double tilt,
                          const Eigen::Vector3d& target, double* z_out) {
  const Eigen::Vector3d c = ptm::CamFromWorld(p.data(), pan, tilt) * target;
  if (z_out) *z_out = c.z();
  return {std::atan2(c.x(), c.z()), std::atan2(c.y(), c.z())};
}

double WrapNear(double q, double ref) {
  while (q - ref > M_PI) q -= 2 * M_PI;
  while (q - ref < -M_PI) q += 2 * M_PI;
  return q;
}

}  // namespace

AimResult AimAt(const PanTiltHead& head, const Eigen::Vector3d& target_in_world, double pan_hint,
                double tilt_hint, double tolerance_rad) {
  AimResult best;
  best.why = "target not reachable within the joint limits";
  const auto p = head.ToParams();
  // Seeds: the closed form of the ideal head (axes through the optical centre, optical axis
  // perpendicular to the tilt axis), both branches; then Newton from each.
  const Rigidd world_from_base = Rigidd::FromParams(p.data());
  const Eigen::Vector3d b = world_from_base.Inverse() * target_in_world;
  // Ideal head (CeilingMounted convention): at (0, 0) the axis is the base x; pan turns about base
  // z; the optical axis direction is (cos pan cos tilt, sin pan cos tilt, sin tilt) in the base.
  const double horiz = std::hypot(b.x(), b.y());
  const double pan0 = std::atan2(b.y(), b.x()) - head.pan.theta_offset;
  const double tilt0 = std::atan2(b.z(), horiz) - head.tilt.theta_offset;
  const double seeds[4][2] = {{pan0, tilt0},
                              {pan0 + M_PI, M_PI - tilt0},
                              {pan_hint, tilt_hint},
                              {pan0, -tilt0}};
  double best_score = std::numeric_limits<double>::infinity();
  for (const auto& s : seeds) {
    double pan = WrapNear(s[0], pan_hint), tilt = s[1];
    int it = 0;
    bool converged = false;
    double z = 0;
    for (; it < 60; ++it) {
      const Eigen::Vector2d e = AxisError(p, pan, tilt, target_in_world, &z);
      if (e.norm() < tolerance_rad && z > 0) {
        converged = true;
        break;
      }
      Eigen::Matrix2d J;
      const double h = 1e-7;
      J.col(0) = (AxisError(p, pan + h, tilt, target_in_world, nullptr) -
                  AxisError(p, pan - h, tilt, target_in_world, nullptr)) / (2 * h);
      J.col(1) = (AxisError(p, pan, tilt + h, target_in_world, nullptr) -
                  AxisError(p, pan, tilt - h, target_in_world, nullptr)) / (2 * h);
      if (std::abs(J.determinant()) < 1e-12) break;
      Eigen::Vector2d step = J.inverse() * e;
      const double n = step.norm();
      if (n > 0.5) step *= 0.5 / n;  // trust region in radians
      pan -= step.x();
      tilt -= step.y();
    }
    if (!converged) {
      const Eigen::Vector2d e = AxisError(p, pan, tilt, target_in_world, &z);
      converged = e.norm() < std::max(tolerance_rad, 1e-10) && z > 0;
    }
    if (!converged) continue;
    pan = WrapNear(pan, pan_hint);
    if (!head.pan_limits.Contains(pan)) {
      // Try the equivalent angle on the other wrap.
      const double alt = pan + (pan < head.pan_limits.min ? 2 * M_PI : -2 * M_PI);
      if (head.pan_limits.Contains(alt)) pan = alt;
    }
    if (!head.pan_limits.Contains(pan) || !head.tilt_limits.Contains(tilt)) continue;
    const double score = std::hypot(pan - pan_hint, tilt - tilt_hint);
    if (score < best_score) {
      best_score = score;
      const Eigen::Vector3d c = ptm::CamFromWorld(p.data(), pan, tilt) * target_in_world;
      best.ok = true;
      best.pan = pan;
      best.tilt = tilt;
      best.iterations = it;
      best.error_rad = std::atan2(std::hypot(c.x(), c.y()), c.z());
      best.why.clear();
    }
  }
  return best;
}

}  // namespace ptm

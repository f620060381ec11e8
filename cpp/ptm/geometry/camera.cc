#include "ptm/geometry/camera.h"

#include <limits>

namespace ptm {

void Camera::SetAngles(double pan_rad, double tilt_rad) {
  pan_ = pan_rad;
  tilt_ = tilt_rad;
  world_from_cam_ = head_.WorldFromCam(pan_rad, tilt_rad);
  cam_from_world_ = world_from_cam_.Inverse();
}

void Camera::Project(const Eigen::Ref<const PointsX3>& points, PointsX2* pixels,
                     Eigen::Matrix<bool, Eigen::Dynamic, 1>* valid,
                     Eigen::Matrix<bool, Eigen::Dynamic, 1>* in_image) const {
  const Eigen::Index n = points.rows();
  pixels->resize(n, 2);
  valid->resize(n);
  if (in_image) in_image->resize(n);
  const auto intr = intrinsics_.ToParams();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d c = cam_from_world_ * Eigen::Vector3d(points.row(i).transpose());
    double px[2];
    const bool ok = ProjectCamPoint(intr.data(), c.data(), px);
    (*valid)(i) = ok;
    if (ok) {
      (*pixels)(i, 0) = px[0];
      (*pixels)(i, 1) = px[1];
    } else {
      (*pixels)(i, 0) = (*pixels)(i, 1) = nan;
    }
    if (in_image) (*in_image)(i) = ok && intrinsics_.InImage(Eigen::Vector2d(px[0], px[1]));
  }
}

void Camera::Unproject(const Eigen::Ref<const PointsX2>& pixels, PointsX3* dirs) const {
  const Eigen::Index n = pixels.rows();
  dirs->resize(n, 3);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::Vector3d ray;
    if (ptm::Unproject(intrinsics_, Eigen::Vector2d(pixels(i, 0), pixels(i, 1)), &ray) &&
        ray.allFinite()) {
      dirs->row(i) = (world_from_cam_.R * ray).transpose();
    } else {
      dirs->row(i).setConstant(nan);
    }
  }
}

}  // namespace ptm

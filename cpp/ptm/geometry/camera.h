// A camera unit: intrinsics + pan-tilt head + the current joint angles. Batch projection of world
// points to pixels and unprojection of pixels to world rays.
#pragma once

#include <string>

#include <Eigen/Core>

#include "ptm/geometry/intrinsics.h"
#include "ptm/geometry/pan_tilt_head.h"

namespace ptm {

using PointsX3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;  // (N, 3) mm
using PointsX2 = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;  // (N, 2) px

class Camera {
 public:
  Camera() = default;
  Camera(std::string id, Intrinsics intrinsics, PanTiltHead head)
      : id_(std::move(id)), intrinsics_(intrinsics), head_(head) {
    SetAngles(0.0, 0.0);
  }

  const std::string& id() const { return id_; }
  const Intrinsics& intrinsics() const { return intrinsics_; }
  const PanTiltHead& head() const { return head_; }
  double pan() const { return pan_; }
  double tilt() const { return tilt_; }

  // Sets the joint angles (rad) and caches cam_from_world.
  void SetAngles(double pan_rad, double tilt_rad);
  const Rigidd& cam_from_world() const { return cam_from_world_; }
  Eigen::Vector3d Center() const { return world_from_cam_.t; }
  Eigen::Vector3d OpticalAxis() const { return world_from_cam_.R.col(2); }

  // Pixels of world points; valid(i) is false (pixel NaN) for points behind the camera. Points
  // outside the image are projected (valid) but flagged by in_image(i) = false.
  void Project(const Eigen::Ref<const PointsX3>& points_in_world, PointsX2* pixels,
               Eigen::Matrix<bool, Eigen::Dynamic, 1>* valid,
               Eigen::Matrix<bool, Eigen::Dynamic, 1>* in_image = nullptr) const;
  // Unit world directions of the rays through the pixels (all from Center()); NaN rows where the
  // pixel is NaN or undistortion fails.
  void Unproject(const Eigen::Ref<const PointsX2>& pixels, PointsX3* directions_in_world) const;

 private:
  std::string id_;
  Intrinsics intrinsics_;
  PanTiltHead head_;
  double pan_ = 0.0, tilt_ = 0.0;
  Rigidd cam_from_world_, world_from_cam_;
};

}  // namespace ptm

// Camera intrinsics: pinhole with square pixels and OpenCV's radial-tangential distortion.
//
// The reference design (Kurihara et al. 2002, eq. 7) writes the focal length in pixels as
// alpha = f * k, f the focal length and k the reciprocal of the pixel pitch (square pixels).
// A point in the camera frame (x right, y down, z along the optical axis, mm) projects as
//   (x_n, y_n) = (X / Z, Y / Z)
//   r^2 = x_n^2 + y_n^2,  radial = 1 + k1 r^2 + k2 r^4
//   x_d = x_n radial + 2 p1 x_n y_n + p2 (r^2 + 2 x_n^2)
//   y_d = y_n radial + p1 (r^2 + 2 y_n^2) + 2 p2 x_n y_n
//   (u, v) = (alpha x_d + cx, alpha y_d + cy)            [pixels; pixel centres at integers]
// which is cv::projectPoints with fx = fy = alpha and distortion (k1, k2, p1, p2). Unprojection
// inverts the distortion by Newton's method (analytic 2x2 Jacobian), exact to ~1e-12 in the
// normalised plane wherever the distortion map is monotonic (the whole image for any sane lens).
#pragma once

#include <array>
#include <cmath>
#include <string>

#include <Eigen/Core>

namespace ptm {

struct Intrinsics {
  // Focal length in pixels, alpha = f * k (paper eq. 7).
  double alpha = 560.0;
  // Principal point in pixels.
  double cx = 255.5;
  double cy = 255.5;
  // Radial distortion coefficients.
  double k1 = 0.0;
  double k2 = 0.0;
  // Tangential distortion coefficients.
  double p1 = 0.0;
  double p2 = 0.0;
  // Image size in pixels.
  int width = 512;
  int height = 512;

  // Parameter block layout used by calibration: [alpha cx cy k1 k2 p1 p2].
  static constexpr int kNumParams = 7;
  std::array<double, kNumParams> ToParams() const { return {alpha, cx, cy, k1, k2, p1, p2}; }
  static Intrinsics FromParams(const double* p, int width, int height);

  // True when the values describe a usable camera; otherwise *why names the bad field.
  bool IsValid(std::string* why = nullptr) const;
  // Horizontal field of view in radians (ignoring distortion).
  double HorizontalFovRad() const { return 2.0 * std::atan(0.5 * width / alpha); }
  bool InImage(const Eigen::Vector2d& px) const {
    return px.x() >= -0.5 && px.y() >= -0.5 && px.x() <= width - 0.5 && px.y() <= height - 0.5;
  }
};

// Applies distortion d = [k1 k2 p1 p2] to the normalised point (x, y).
template <typename T>
void Distort(const T* d, const T& x, const T& y, T* xd, T* yd) {
  const T x2 = x * x, y2 = y * y, xy = x * y;
  const T r2 = x2 + y2;
  const T radial = T(1) + d[0] * r2 + d[1] * r2 * r2;
  *xd = x * radial + T(2) * d[2] * xy + d[3] * (r2 + T(2) * x2);
  *yd = y * radial + d[2] * (r2 + T(2) * y2) + T(2) * d[3] * xy;
}

// Projects a camera-frame point with the 7 parameters [alpha cx cy k1 k2 p1 p2]. Returns false
// (pixel untouched) when the point is not in front of the camera.
template <typename T>
bool ProjectCamPoint(const T* intr, const T* point_in_cam, T* pixel) {
  if (!(point_in_cam[2] > T(0))) return false;
  const T x = point_in_cam[0] / point_in_cam[2];
  const T y = point_in_cam[1] / point_in_cam[2];
  T xd, yd;
  Distort(intr + 3, x, y, &xd, &yd);
  pixel[0] = intr[0] * xd + intr[1];
  pixel[1] = intr[0] * yd + intr[2];
  return true;
}

// Normalised undistorted coordinates of a distorted normalised point; false if Newton fails.
bool UndistortNormalized(const Intrinsics& intr, double xd, double yd, double* x, double* y);

// Pixel of a camera-frame point; false when behind the camera.
bool Project(const Intrinsics& intr, const Eigen::Vector3d& point_in_cam, Eigen::Vector2d* pixel);
// Unit ray in the camera frame through a pixel; false when undistortion does not converge.
bool Unproject(const Intrinsics& intr, const Eigen::Vector2d& pixel, Eigen::Vector3d* ray_in_cam);

}  // namespace ptm

#include "ptm/geometry/intrinsics.h"

#include <sstream>

namespace ptm {

Intrinsics Intrinsics::FromParams(const double* p, int width, int height) {
  Intrinsics in;
  in.alpha = p[0];
  in.cx = p[1];
  in.cy = p[2];
  in.k1 = p[3];
  in.k2 = p[4];
  in.p1 = p[5];
  in.p2 = p[6];
  in.width = width;
  in.height = height;
  return in;
}

bool Intrinsics::IsValid(std::string* why) const {
  auto fail = [&](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  const double vals[] = {alpha, cx, cy, k1, k2, p1, p2};
  for (double v : vals)
    if (!std::isfinite(v)) return fail("intrinsics contain a non-finite value");
  if (!(alpha > 0)) return fail("alpha (focal length in px) must be > 0");
  if (width <= 0 || height <= 0) return fail("image size must be positive");
  if (cx < 0 || cy < 0 || cx > width || cy > height) return fail("principal point outside image");
  return true;
}

bool UndistortNormalized(const Intrinsics& intr, double xd, double yd, double* x_out,
                         double* y_out) {
  const double d[4] = {intr.k1, intr.k2, intr.p1, intr.p2};
  double x = xd, y = yd;
  for (int iter = 0; iter < 50; ++iter) {
    double fx, fy;
    Distort(d, x, y, &fx, &fy);
    const double ex = fx - xd, ey = fy - yd;
    if (ex * ex + ey * ey < 1e-30) break;
    // Jacobian of Distort at (x, y).
    const double r2 = x * x + y * y;
    const double radial = 1 + d[0] * r2 + d[1] * r2 * r2;
    const double dradial = 2 * d[0] + 4 * d[1] * r2;  // d radial / d(r2) * 2
    const double j00 = radial + x * dradial * x + 2 * d[2] * y + d[3] * 6 * x;
    const double j01 = x * dradial * y + 2 * d[2] * x + d[3] * 2 * y;
    const double j10 = y * dradial * x + d[2] * 2 * x + 2 * d[3] * y;
    const double j11 = radial + y * dradial * y + d[2] * 6 * y + 2 * d[3] * x;
    const double det = j00 * j11 - j01 * j10;
    if (!(std::abs(det) > 1e-12)) return false;
    x -= (j11 * ex - j01 * ey) / det;
    y -= (-j10 * ex + j00 * ey) / det;
    if (!std::isfinite(x) || !std::isfinite(y)) return false;
  }
  double fx, fy;
  Distort(d, x, y, &fx, &fy);
  if (std::hypot(fx - xd, fy - yd) > 1e-10) return false;
  *x_out = x;
  *y_out = y;
  return true;
}

bool Project(const Intrinsics& intr, const Eigen::Vector3d& point_in_cam, Eigen::Vector2d* pixel) {
  const auto p = intr.ToParams();
  return ProjectCamPoint(p.data(), point_in_cam.data(), pixel->data());
}

bool Unproject(const Intrinsics& intr, const Eigen::Vector2d& pixel, Eigen::Vector3d* ray_in_cam) {
  const double xd = (pixel.x() - intr.cx) / intr.alpha;
  const double yd = (pixel.y() - intr.cy) / intr.alpha;
  double x, y;
  if (!UndistortNormalized(intr, xd, yd, &x, &y)) return false;
  *ray_in_cam = Eigen::Vector3d(x, y, 1.0).normalized();
  return true;
}

}  // namespace ptm

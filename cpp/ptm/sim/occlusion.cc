#include "ptm/sim/occlusion.h"

#include <algorithm>
#include <cmath>

namespace ptm::sim {

double PointSegmentDistance2(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                             const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0.0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).squaredNorm();
}

double SegmentSegmentDistance2(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                               const Eigen::Vector3d& q0, const Eigen::Vector3d& q1) {
  const Eigen::Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  constexpr double kEps = 1e-18;
  double s = 0.0, t = 0.0;
  if (a <= kEps && e <= kEps) return r.squaredNorm();
  if (a <= kEps) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kEps) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2);
      const double denom = a * e - b * b;
      s = denom > kEps * a * e ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p0 + s * d1) - (q0 + t * d2)).squaredNorm();
}

namespace {
bool MeanOf(const std::vector<int>& idx,
            const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>& pts,
            Eigen::Vector3d* mean) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (int i : idx) {
    if (i < 0 || i >= pts.rows()) continue;
    const Eigen::Vector3d p = pts.row(i).transpose();
    if (!p.allFinite()) continue;
    sum += p;
    ++n;
  }
  if (n == 0) return false;
  *mean = sum / n;
  return true;
}
}  // namespace

std::vector<PlacedCapsule> PlaceCapsules(
    const std::vector<Capsule>& capsules,
    const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>& points) {
  std::vector<PlacedCapsule> out;
  out.reserve(capsules.size());
  for (const Capsule& c : capsules) {
    PlacedCapsule p;
    if (!MeanOf(c.end_a, points, &p.a) || !MeanOf(c.end_b, points, &p.b)) continue;
    p.radius_mm = c.radius_mm;
    p.source = &c;
    out.push_back(p);
  }
  return out;
}

bool CapsuleHides(const PlacedCapsule& capsule, const Eigen::Vector3d& eye,
                  const Eigen::Vector3d& point, int index) {
  const Capsule& src = *capsule.source;
  if (std::find(src.end_a.begin(), src.end_a.end(), index) != src.end_a.end()) return false;
  if (std::find(src.end_b.begin(), src.end_b.end(), index) != src.end_b.end()) return false;
  const double r2 = capsule.radius_mm * capsule.radius_mm;
  if (PointSegmentDistance2(point, capsule.a, capsule.b) < r2) return false;
  return SegmentSegmentDistance2(eye, point, capsule.a, capsule.b) < r2;
}

}  // namespace ptm::sim

// Occlusion of markers by the body (capsules) and by other markers.
//
// The body is approximated by capsules (the set of points within radius_mm of a segment A-B),
// whose ends are the means of given markers of the frame (e.g. a thigh from the hip markers to
// the knee markers). A marker is hidden from a camera by a capsule when the line of sight from
// the optical centre to the marker passes within the radius of the capsule's axis, except
//   * a marker that defines one of the capsule's ends (it lies on the axis by construction), and
//   * a marker that is itself inside the capsule (a surface marker the crude capsule swallowed:
//     without the exemption it would be hidden from every camera).
// A marker is hidden by another marker when the other is nearer the camera and its image disk
// covers this marker's image centre.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace ptm::sim {

struct Capsule {
  std::vector<int> end_a;  // marker indices whose mean is end A
  std::vector<int> end_b;  // marker indices whose mean is end B (may equal end_a: a sphere)
  double radius_mm = 50.0;
};

// Squared distance between the segments [p0, p1] and [q0, q1] (Ericson, "Real-Time Collision
// Detection", 5.1.9), robust to degenerate (point) segments.
double SegmentSegmentDistance2(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                               const Eigen::Vector3d& q0, const Eigen::Vector3d& q1);

// Squared distance from point p to the segment [a, b].
double PointSegmentDistance2(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                             const Eigen::Vector3d& b);

// A capsule placed in one frame: its axis end points, radius and the markers that define it.
struct PlacedCapsule {
  Eigen::Vector3d a, b;
  double radius_mm;
  const Capsule* source;
};

// Places the capsules in a frame of marker positions (rows NaN = missing). A capsule whose end
// has no visible marker is left out (the body part is not known in this frame).
std::vector<PlacedCapsule> PlaceCapsules(
    const std::vector<Capsule>& capsules,
    const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>& points);

// True when a placed capsule hides `point` (marker `index`) from `eye` (rules above).
bool CapsuleHides(const PlacedCapsule& capsule, const Eigen::Vector3d& eye,
                  const Eigen::Vector3d& point, int index);

}  // namespace ptm::sim

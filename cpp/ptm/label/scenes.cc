#include "ptm/label/scenes.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Geometry>

namespace ptm::label {

namespace {

double Uniform(std::mt19937_64& rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }

bool DistancesDistinct(const std::vector<Eigen::Vector3d>& pts, double min_sep, double min_gap) {
  std::vector<double> d;
  for (size_t a = 0; a < pts.size(); ++a)
    for (size_t b = a + 1; b < pts.size(); ++b) d.push_back((pts[a] - pts[b]).norm());
  std::sort(d.begin(), d.end());
  if (!d.empty() && d[0] < min_sep) return false;
  for (size_t k = 1; k < d.size(); ++k)
    if (d[k] - d[k - 1] < min_gap) return false;
  return true;
}

Eigen::Vector3d RandomInBox(std::mt19937_64& rng, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  return Eigen::Vector3d(Uniform(rng, lo(0), hi(0)), Uniform(rng, lo(1), hi(1)), Uniform(rng, lo(2), hi(2)));
}

}  // namespace

Eigen::Matrix3d RandomRotation(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  q.normalize();
  return q.toRotationMatrix();
}

std::vector<Eigen::Vector3d> RandomPolyhedron(int num_markers, double size_mm, double min_gap_mm, std::mt19937_64& rng) {
  for (int attempt = 0; attempt < 100000; ++attempt) {
    std::vector<Eigen::Vector3d> pts;
    for (int k = 0; k < num_markers; ++k) {
      bool placed = false;
      for (int t = 0; t < 2000 && !placed; ++t) {
        pts.push_back(RandomInBox(rng, Eigen::Vector3d::Constant(-size_mm / 2), Eigen::Vector3d::Constant(size_mm / 2)));
        if (DistancesDistinct(pts, 0.3 * size_mm, min_gap_mm) && (pts.size() < 3 || PlanarSpread(pts) > 0.2))
          placed = true;
        else
          pts.pop_back();
      }
      if (!placed) break;
    }
    if (static_cast<int>(pts.size()) == num_markers) return pts;
  }
  throw std::runtime_error("RandomPolyhedron: no layout found");
}

Scene MakeScene(const std::vector<Eigen::Vector3d>& markers, std::mt19937_64& rng, double dropout, int ghosts,
                double noise_mm) {
  std::vector<std::pair<Eigen::Vector3d, int>> pts;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
  std::normal_distribution<double> noise(0.0, noise_mm > 0 ? noise_mm : 1.0);
  for (int k = 0; k < static_cast<int>(markers.size()); ++k) {
    lo = lo.cwiseMin(markers[k]);
    hi = hi.cwiseMax(markers[k]);
    if (Uniform(rng, 0, 1) < dropout) continue;
    Eigen::Vector3d x = markers[k];
    if (noise_mm > 0) x += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    pts.emplace_back(x, k);
  }
  lo.array() -= 100.0;
  hi.array() += 100.0;
  for (int g = 0; g < ghosts; ++g) {
    for (int t = 0; t < 1000; ++t) {
      const Eigen::Vector3d x = RandomInBox(rng, lo, hi);
      bool far = true;
      for (const auto& m : markers) far = far && (m - x).norm() >= 30.0;
      if (far || t == 999) {
        pts.emplace_back(x, -1);
        break;
      }
    }
  }
  std::shuffle(pts.begin(), pts.end(), rng);
  Scene s;
  for (const auto& [x, id] : pts) {
    s.xyz.insert(s.xyz.end(), {x(0), x(1), x(2)});
    s.truth.push_back(id);
  }
  return s;
}

Table1Case MakeTable1Case(int markers_per_part, int num_points, uint64_t seed) {
  if (num_points < 6 * markers_per_part)
    throw std::invalid_argument("MakeTable1Case: " + std::to_string(num_points) + " points cannot hold 6 parts of " +
                                std::to_string(markers_per_part));
  std::mt19937_64 rng(seed);
  const std::vector<Eigen::Vector3d> shape = RandomPolyhedron(markers_per_part, 250.0, 4.0, rng);
  Table1Case tc;
  for (int p = 0; p < 6; ++p) {
    PartModel part;
    part.name = "poly" + std::to_string(p);
    for (int k = 0; k < markers_per_part; ++k) {
      part.markers.push_back(tc.model.num_markers());
      tc.model.marker_names.push_back(part.name + "_" + std::to_string(k));
    }
    part.local_mm = shape;
    part.tolerance_mm = 2.0;
    tc.model.parts.push_back(part);
  }
  std::vector<Eigen::Vector3d> world;
  std::vector<Eigen::Vector3d> centres;
  for (int p = 0; p < 6; ++p) {
    Eigen::Vector3d c;
    for (int t = 0; t < 10000; ++t) {
      c = RandomInBox(rng, Eigen::Vector3d::Constant(-850), Eigen::Vector3d::Constant(850));
      bool far = true;
      for (const auto& o : centres) far = far && (o - c).norm() > 450.0;
      if (far) break;
    }
    centres.push_back(c);
    const Eigen::Matrix3d r = RandomRotation(rng);
    for (const auto& x : shape) world.push_back(r * x + c);
  }
  Scene s = MakeScene(world, rng, 0.0, 0, 0.2);
  // Other markers: random, at least 30 mm from everything.
  std::vector<Eigen::Vector3d> all = world;
  while (s.num_points() < num_points) {
    const Eigen::Vector3d x = RandomInBox(rng, Eigen::Vector3d::Constant(-1000), Eigen::Vector3d::Constant(1000));
    bool far = true;
    for (const auto& o : all) far = far && (o - x).norm() > 30.0;
    if (!far) continue;
    all.push_back(x);
    s.xyz.insert(s.xyz.end(), {x(0), x(1), x(2)});
    s.truth.push_back(-1);
  }
  // Shuffle the rows.
  std::vector<int> perm(s.num_points());
  for (int k = 0; k < s.num_points(); ++k) perm[k] = k;
  std::shuffle(perm.begin(), perm.end(), rng);
  Scene out;
  for (int k : perm) {
    out.xyz.insert(out.xyz.end(), {s.xyz[3 * k], s.xyz[3 * k + 1], s.xyz[3 * k + 2]});
    out.truth.push_back(s.truth[k]);
  }
  tc.scene = std::move(out);
  return tc;
}

namespace {

struct SegmentSpec {
  const char* name;
  int parent;
  Eigen::Vector3d joint;  // in parent frame, mm
  Eigen::Vector3d axis;  // segment direction in its own frame
  double length, radius;
  int num_markers;
};

}  // namespace

void ArticulatedBody::Finish(uint64_t seed) {
  std::mt19937_64 motion_rng(seed * 7 + 3);
  std::normal_distribution<double> g(0.0, 1.0);
  for (Segment& s : segments_) {
    s.swing_axis = Eigen::Vector3d(g(motion_rng), g(motion_rng), g(motion_rng)).normalized();
    s.amplitude = Uniform(motion_rng, 10, 35) * M_PI / 180.0;
    s.frequency = Uniform(motion_rng, 0.5, 1.5);
    s.phase = Uniform(motion_rng, 0, 2 * M_PI);
  }
  // Links: for every parent/child pair, the two marker pairs whose distance varies least over
  // random poses, with the observed range widened by 8 mm (the labeling element model).
  std::mt19937_64 rng(seed ^ 0x9e3779b97f4a7c15ull);
  std::vector<std::vector<Eigen::Vector3d>> poses;
  for (int s = 0; s < 300; ++s) poses.push_back(Pose(rng, 35.0));
  for (int p = 0; p < model_.num_parts(); ++p) {
    const int parent = segments_[p].parent;
    if (parent < 0) continue;
    struct Band {
      double range, lo, hi;
      int a, b;
    };
    std::vector<Band> bands;
    for (int a : model_.parts[parent].markers)
      for (int b : model_.parts[p].markers) {
        double lo = 1e300, hi = 0;
        for (const auto& w : poses) {
          const double d = (w[a] - w[b]).norm();
          lo = std::min(lo, d);
          hi = std::max(hi, d);
        }
        bands.push_back({hi - lo, lo, hi, a, b});
      }
    std::sort(bands.begin(), bands.end(), [](const Band& x, const Band& y) { return x.range < y.range; });
    LinkModel link;
    link.part_a = parent;
    link.part_b = p;
    for (int k = 0; k < 2 && k < static_cast<int>(bands.size()); ++k)
      link.bands.push_back({bands[k].a, bands[k].b, std::max(0.0, bands[k].lo - 8.0), bands[k].hi + 8.0});
    model_.links.push_back(link);
  }
  model_.Check();
}

ArticulatedBody ArticulatedBody::FullBody48(uint64_t seed) {
  const Eigen::Vector3d down(0, 0, -1), up(0, 0, 1), fwd(1, 0, 0);
  const std::vector<SegmentSpec> specs = {
      {"pelvis", -1, {0, 0, 0}, up, 120, 130, 4},
      {"chest", 0, {0, 0, 120}, up, 380, 140, 3},
      {"head", 1, {0, 0, 420}, up, 220, 90, 3},
      {"l_upperarm", 1, {0, 190, 360}, down, 300, 50, 3},
      {"l_forearm", 3, {0, 0, -300}, down, 260, 40, 3},
      {"l_hand", 4, {0, 0, -260}, down, 160, 40, 3},
      {"r_upperarm", 1, {0, -190, 360}, down, 300, 50, 3},
      {"r_forearm", 6, {0, 0, -300}, down, 260, 40, 3},
      {"r_hand", 7, {0, 0, -260}, down, 160, 40, 3},
      {"l_thigh", 0, {0, 90, -60}, down, 420, 70, 3},
      {"l_shank", 9, {0, 0, -420}, down, 400, 55, 4},
      {"l_foot", 10, {0, 0, -400}, fwd, 200, 45, 3},
      {"r_thigh", 0, {0, -90, -60}, down, 420, 70, 3},
      {"r_shank", 12, {0, 0, -420}, down, 400, 55, 4},
      {"r_foot", 13, {0, 0, -400}, fwd, 200, 45, 3},
  };
  ArticulatedBody body;
  std::mt19937_64 rng(seed);
  for (const SegmentSpec& s : specs) {
    // Markers on a cylinder around the segment axis, resampled until the part is asymmetric
    // (all inter-marker distances distinct by >= 5 mm, no vertex pair closer than 40 mm).
    const Eigen::Vector3d axis = s.axis.normalized();
    const Eigen::Vector3d ortho = std::abs(axis(0)) < 0.9 ? Eigen::Vector3d(1, 0, 0) : Eigen::Vector3d(0, 1, 0);
    const Eigen::Vector3d e1 = axis.cross(ortho).normalized(), e2 = axis.cross(e1);
    std::vector<Eigen::Vector3d> local;
    for (int attempt = 0; attempt < 200000; ++attempt) {
      local.clear();
      for (int k = 0; k < s.num_markers; ++k) {
        const double t = Uniform(rng, 0.1, 0.9) * s.length;
        const double th = Uniform(rng, 0, 2 * M_PI);
        const double r = s.radius * Uniform(rng, 0.8, 1.2);
        local.push_back(t * axis + r * (std::cos(th) * e1 + std::sin(th) * e2));
      }
      if (DistancesDistinct(local, 40.0, 5.0) && PlanarSpread(local) > 0.15) break;
    }
    PartModel part;
    part.name = s.name;
    part.local_mm = local;
    part.tolerance_mm = 3.0;
    for (int k = 0; k < s.num_markers; ++k) {
      part.markers.push_back(body.model_.num_markers());
      body.model_.marker_names.push_back(std::string(s.name) + "_" + std::to_string(k));
    }
    body.model_.parts.push_back(part);
    body.segments_.push_back({s.parent, s.joint});
  }
  body.Finish(seed);
  return body;
}

ArticulatedBody ArticulatedBody::Table3(uint64_t seed) {
  // Keep pelvis, chest, head and the thighs, each made a tetrahedron (4 markers, 20 in total).
  const Eigen::Vector3d down(0, 0, -1), up(0, 0, 1);
  const std::vector<SegmentSpec> specs = {
      {"pelvis", -1, {0, 0, 0}, up, 120, 130, 4},    {"chest", 0, {0, 0, 120}, up, 380, 140, 4},
      {"head", 1, {0, 0, 420}, up, 220, 90, 4},      {"l_thigh", 0, {0, 90, -60}, down, 420, 70, 4},
      {"r_thigh", 0, {0, -90, -60}, down, 420, 70, 4},
  };
  ArticulatedBody body;
  std::mt19937_64 rng(seed + 17);
  for (const SegmentSpec& s : specs) {
    const Eigen::Vector3d axis = s.axis.normalized();
    const Eigen::Vector3d e1 = axis.cross(Eigen::Vector3d(1, 0, 0)).normalized(), e2 = axis.cross(e1);
    std::vector<Eigen::Vector3d> local;
    for (int attempt = 0; attempt < 200000; ++attempt) {
      local.clear();
      for (int k = 0; k < s.num_markers; ++k) {
        const double t = Uniform(rng, 0.1, 0.9) * s.length;
        const double th = Uniform(rng, 0, 2 * M_PI);
        local.push_back(t * axis + s.radius * Uniform(rng, 0.8, 1.2) * (std::cos(th) * e1 + std::sin(th) * e2));
      }
      if (DistancesDistinct(local, 40.0, 5.0) && PlanarSpread(local) > 0.15) break;
    }
    PartModel part;
    part.name = s.name;
    part.local_mm = local;
    part.tolerance_mm = 3.0;
    for (int k = 0; k < s.num_markers; ++k) {
      part.markers.push_back(body.model_.num_markers());
      body.model_.marker_names.push_back(std::string(s.name) + "_" + std::to_string(k));
    }
    body.model_.parts.push_back(part);
    body.segments_.push_back({s.parent, s.joint});
  }
  body.Finish(seed);
  return body;
}

std::vector<Eigen::Vector3d> ArticulatedBody::Pose(std::mt19937_64& rng, double max_angle_deg) const {
  const int np = model_.num_parts();
  std::vector<RigidTransform> world_from_seg(np);
  for (int p = 0; p < np; ++p) {
    RigidTransform local;
    if (segments_[p].parent < 0) {
      local.rotation = RandomRotation(rng);
      local.translation = RandomInBox(rng, Eigen::Vector3d::Constant(-2000), Eigen::Vector3d::Constant(2000));
      world_from_seg[p] = local;
    } else {
      std::normal_distribution<double> g(0.0, 1.0);
      const Eigen::Vector3d axis = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
      const double angle = Uniform(rng, 0, max_angle_deg) * M_PI / 180.0;
      const RigidTransform& parent = world_from_seg[segments_[p].parent];
      world_from_seg[p].rotation = parent.rotation * Eigen::AngleAxisd(angle, axis).toRotationMatrix();
      world_from_seg[p].translation = parent * segments_[p].joint_in_parent;
    }
  }
  std::vector<Eigen::Vector3d> world(model_.num_markers());
  for (int p = 0; p < np; ++p) {
    const PartModel& part = model_.parts[p];
    for (size_t k = 0; k < part.markers.size(); ++k) world[part.markers[k]] = world_from_seg[p] * part.local_mm[k];
  }
  return world;
}

std::vector<Eigen::Vector3d> ArticulatedBody::Motion(double t) const {
  const int np = model_.num_parts();
  std::vector<RigidTransform> world_from_seg(np);
  for (int p = 0; p < np; ++p) {
    const Segment& s = segments_[p];
    const double angle = s.amplitude * std::sin(2 * M_PI * s.frequency * t + s.phase);
    if (s.parent < 0) {
      // The trunk sways (a fifth of a limb's swing) while the body turns slowly.
      world_from_seg[p].rotation = Eigen::AngleAxisd(0.3 * t, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                                   Eigen::AngleAxisd(0.2 * angle, s.swing_axis).toRotationMatrix();
      world_from_seg[p].translation = Eigen::Vector3d(1000.0 * t, 200.0 * std::sin(t), 1000.0);
    } else {
      const RigidTransform& parent = world_from_seg[s.parent];
      world_from_seg[p].rotation = parent.rotation * Eigen::AngleAxisd(angle, s.swing_axis).toRotationMatrix();
      world_from_seg[p].translation = parent * s.joint_in_parent;
    }
  }
  std::vector<Eigen::Vector3d> world(model_.num_markers());
  for (int p = 0; p < np; ++p) {
    const PartModel& part = model_.parts[p];
    for (size_t k = 0; k < part.markers.size(); ++k) world[part.markers[k]] = world_from_seg[p] * part.local_mm[k];
  }
  return world;
}

Scene ArticulatedBody::Sample(std::mt19937_64& rng, double dropout, int ghosts, double noise_mm,
                              double max_angle_deg) const {
  return MakeScene(Pose(rng, max_angle_deg), rng, dropout, ghosts, noise_mm);
}

}  // namespace ptm::label

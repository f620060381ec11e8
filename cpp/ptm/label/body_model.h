// Body model for realtime labeling (Kurihara et al. 2002, section 3).
//
// A body is a set of rigid parts, each a polyhedron of >= 3 named markers with coordinates in
// the part frame (mm), plus the paper's labeling element model (Figs. 9-10): links between
// adjacent parts, each a list of distance bands between a marker of one part and an "adjacent
// external marker" of the other. A marker may belong to several parts (a joint marker shared
// by thigh and shank); the whole-body search then requires the parts to agree on it. Extras are
// markers in no rigid part, labeled through distance bands to markers of named parts.
//
// Invariants (checked by Check()): marker names unique and non-empty; every part has >= 3
// distinct markers that are not collinear; a marker appears at most once per part; link and
// extra references point to existing parts/markers; every band has 0 <= min <= max; every
// joint has finite coordinates and a tolerance > 0.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace ptm::label {

// One rigid polyhedron.
struct PartModel {
  std::string name;
  // Indices into BodyModel::marker_names, one per vertex.
  std::vector<int> markers;
  // Vertex positions in the part frame, mm; same order as `markers`.
  std::vector<Eigen::Vector3d> local_mm;
  // Largest accepted deviation of an inter-marker distance, and of a marker position from the
  // rigidly fitted model, mm (skin motion + reconstruction noise).
  double tolerance_mm = 5.0;
  // Optional per-vertex position tolerance, mm (same order as `markers`; empty: tolerance_mm for
  // every vertex). A pair's distance band is then min(tolerance_mm, tol_i + tol_j), which the
  // triangle inequality guarantees for deviations within tol_i and tol_j.
  std::vector<double> marker_tolerance_mm;
};

// Distance band between marker_a (of part_a) and marker_b (of part_b), mm.
struct LinkBand {
  int marker_a = -1;
  int marker_b = -1;
  double min_mm = 0.0;
  double max_mm = 0.0;
};

// A joint between two adjacent parts: a point fixed in both part frames (a ball joint's centre,
// or the point of a hinge axis nearest both parts), at most tolerance_mm apart when the two
// fitted poses are applied. Unlike a distance band it constrains the whole pose of each part,
// so it tells apart orientations of a near-symmetric cluster and congruent clusters on
// different segments.
struct LinkJoint {
  Eigen::Vector3d local_a = Eigen::Vector3d::Zero();  // in part_a's frame, mm
  Eigen::Vector3d local_b = Eigen::Vector3d::Zero();  // in part_b's frame, mm
  double tolerance_mm = 0.0;
};

// Labeling element model link between two adjacent parts.
struct LinkModel {
  int part_a = -1;
  int part_b = -1;
  std::vector<LinkBand> bands;
  std::vector<LinkJoint> joints;  // optional
};

// Distance band from an extra marker to a marker of a part, mm.
struct ExtraBand {
  int part = -1;
  int marker = -1;  // index into marker_names; must belong to `part`
  double min_mm = 0.0;
  double max_mm = 0.0;
};

// A marker in no rigid part, labeled through its distance bands to labeled part markers.
struct ExtraModel {
  int marker = -1;
  std::vector<ExtraBand> bands;
};

struct BodyModel {
  std::vector<std::string> marker_names;
  std::vector<PartModel> parts;
  std::vector<LinkModel> links;
  std::vector<ExtraModel> extras;

  int num_markers() const { return static_cast<int>(marker_names.size()); }
  int num_parts() const { return static_cast<int>(parts.size()); }

  // False with a message naming the part and marker when an invariant above is broken.
  bool IsValid(std::string* why) const;
  // Throws std::invalid_argument with the IsValid() message.
  void Check() const;
};

// Largest 3-point "flatness": returns the smallest singular value ratio used by the collinearity
// check, i.e. sigma_2 / sigma_1 of the centred vertex cloud (0 for collinear points).
double PlanarSpread(const std::vector<Eigen::Vector3d>& points);

}  // namespace ptm::label

// A body model compiled for the search (Kurihara et al. 2002, section 3.1): per part its ranked
// triangles and tolerances, and the labeling element model as per-part lists (shared markers,
// link bands, joints, neighbours), with the symmetry and search classes that let identical
// parts be searched once and interchangeable ones be taken in one order.
#pragma once

#include <vector>

#include <Eigen/Dense>

#include "ptm/label/body_model.h"
#include "ptm/label/part_search.h"

namespace ptm::label {

struct CompiledBody {
  struct SharedRef {
    int local, other_part, other_local;
  };
  struct LinkRef {
    int other_part, local, other_local;
    float min_mm, max_mm;  // the band the fit saw: within it (+ slack) the link corroborates
    // Beyond this the pair is impossible: the band plus its slack, widened to what a pinning
    // joint of the link allows in any posture (the band itself is one posture's range).
    float reject_min_mm, reject_max_mm;
    // The band widened by its slack (kBandSlackMm + a quarter of its width): within it the
    // link corroborates (BandCorroborates).
    double corroborate_min_mm, corroborate_max_mm;
  };
  struct JointRef {
    int other_part;
    Eigen::Vector3d local, other_local;  // the joint in this part's frame and in the other's
    double tolerance_mm;
  };
  struct ExtraRef {
    int part, local;
    float min_mm, max_mm;
  };
  std::vector<CompiledPart> parts;
  std::vector<std::vector<int>> part_markers;  // per part: global marker of each local vertex
  std::vector<std::vector<SharedRef>> shared;  // per part
  std::vector<std::vector<LinkRef>> links;  // per part, both directions
  std::vector<std::vector<JointRef>> joints;  // per part, both directions
  std::vector<std::vector<int>> neighbours;  // per part: the parts it is linked to (bands or joints)
  // Per part: the parts whose choice constrains its candidates (neighbours, and parts sharing a marker).
  std::vector<std::vector<int>> constrained;
  // Per part: the lowest-index part it is interchangeable with (identical rigid model and
  // tolerance, no links, shared markers or extras), or -1. The search breaks this symmetry by
  // requiring interchangeable parts to take candidates in increasing order of their first point.
  std::vector<int> symmetry_class;
  // Marker permutations that exchange two identical subjects (linked groups of parts with the
  // same parts, links and joints in the same order, as a scene of one model used twice has):
  // subject_swaps[i][m] is the marker that m becomes. Which of two identical subjects is which
  // is no evidence of a frame's points, so a rival labeling that differs from the chosen one only
  // by such an exchange is no rival (MarkDifferent).
  std::vector<std::vector<int>> subject_swaps;
  // Per part: the lowest-index part with an identical rigid model (geometry and tolerances, links
  // not considered), or -1. Identical parts have identical search results, computed once.
  std::vector<int> search_class;
  std::vector<int> extra_marker;  // per extra: global marker index
  std::vector<std::vector<ExtraRef>> extras;  // per extra
  std::vector<char> shared_marker;  // per global marker: in more than one part
  int num_markers = 0;
};

// A joint at most this loose pins its two parts (a ball or hinge; looser ones span an unmarked
// segment, such as a pelvis-shank link over the thigh, and pin nothing).
constexpr double kPinningJointMm = 30.0;
// A band's slack: a distance this far outside the band (mm, plus a quarter of its width) is a
// posture a little beyond the fit's, still corroborating.
constexpr double kBandSlackMm = 10.0;

CompiledBody CompileBody(const BodyModel& model, int max_triangles);

}  // namespace ptm::label

// Per-part polyhedron search (Kurihara et al. 2002, section 3.1, steps 2-3).
//
// Step 2, triangle search: the part's triangles are ranked by distinctiveness (the asymmetry
// rule of section 3.2: least isosceles first, then longest shortest edge, never near-collinear).
// For triangle (a, b, c) with edges d_ab, d_ac, d_bc, every pair at d_ab +- tol is read from the
// sorted distance table (both orientations) and completed by every point k with
// |ik| = d_ac +- tol and |jk| = d_bc +- tol. Further triangles are tried only while no candidate
// with every marker found exists (which recovers parts whose best triangle lost a marker), or
// always when the part has a look-alike elsewhere in the body (CompiledPart::has_lookalike).
//
// Step 3, confirmation: the remaining vertices are predicted in the frame of the found triangle
// with eq. 1, r = s p + t q + u (p x q), using the (s, t, u) of eq. 2, and taken from the nearest
// unused point within confirm_factor * tol. All found vertices are then registered by least
// squares (Kabsch), missing vertices are searched again at the fitted positions, and the
// candidate is kept only if every found vertex lies within tol of the fitted model. Missing
// vertices are estimated from the fitted pose (flagged as estimated by the caller).
//
// SearchPartReference() is the paper's method as written: linear scans of the unsorted pair list
// for every triangle edge, same confirmation. It is the baseline for speed ratios and is tested
// to find the same candidates as SearchPart().
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Dense>

#include "ptm/label/body_model.h"
#include "ptm/label/distance_table.h"
#include "ptm/label/rigid_fit.h"

namespace ptm::label {

struct TriangleSpec {
  int a = 0, b = 0, c = 0;  // local vertex indices
  float d_ab = 0, d_ac = 0, d_bc = 0;  // edge lengths, mm
  float t_ab = 0, t_ac = 0, t_bc = 0;  // edge distance tolerances, mm
  double score = 0;  // distinctiveness (higher first)
  std::vector<Eigen::Vector3d> stu;  // eq. 2 coefficients of every local vertex in this triangle's frame
};

// Ranks every non-degenerate triangle of the part, most distinctive first, keeping at most
// max_triangles (0 = all). Triangle score: min(1, min edge gap / (2 tol)) dominates (a triangle
// whose edges differ by > 2 tol has no orientation ambiguity), then the shortest edge length.
std::vector<TriangleSpec> RankTriangles(const PartModel& part, int max_triangles);

// Distance band half-width of edge (a, b) (local indices), mm.
double EdgeTolerance(const PartModel& part, int a, int b);

// A part ready for searching.
struct CompiledPart {
  int num_markers = 0;
  float tolerance = 0;  // the part's tolerance_mm (scales the residual score)
  std::vector<float> vertex_tolerance;  // position tolerance per vertex, mm
  std::vector<Eigen::Vector3d> local;
  std::vector<TriangleSpec> triangles;
  // Some triangle of this part also fits three markers of another part of the body (congruent
  // cluster plates): a complete candidate may then lie on the other part's points, so every
  // ranked triangle is searched (a triangle avoiding a marker missing here still finds the part).
  bool has_lookalike = false;
};

struct Candidate {
  int num_found = 0;
  double rms_mm = 0;
  double score = 0;  // num_found * kSupportWeight - rms / tol
  RigidTransform world_from_part;
};

constexpr double kSupportWeight = 1000.0;

// All candidates of one part in one frame. mapping(c)[m] is the point of local vertex m or -1;
// position(c)[m] is the observed point, or the pose-estimated position when missing.
class CandidateSet {
 public:
  void Reset(int num_markers);
  int size() const { return static_cast<int>(candidates_.size()); }
  int num_markers() const { return num_markers_; }
  const Candidate& operator[](int c) const { return candidates_[c]; }
  const int* mapping(int c) const { return mapping_.data() + static_cast<size_t>(c) * num_markers_; }
  const Eigen::Vector3d* position(int c) const { return position_.data() + static_cast<size_t>(c) * num_markers_; }
  // Adds unless an identical mapping exists; keeps the set sorted by score (desc), capped.
  bool Add(const Candidate& cand, const int* mapping, const Eigen::Vector3d* position, int max_candidates);
  bool HasTriangle(int a, int b, int c, int pa, int pb, int pc) const;
  bool HasFull() const;
  // Replaces every point index k by to_original[k] (after a search in a sub-cloud).
  void RemapPoints(const std::vector<int>& to_original);

  int triangle_hits = 0;  // triangles matched before confirmation (the paper's candidate count)
  int triangles_searched = 0;

 private:
  int num_markers_ = 0;
  std::vector<Candidate> candidates_;
  std::vector<int> mapping_;
  std::vector<Eigen::Vector3d> position_;
};

struct PartSearchOptions {
  int max_candidates = 64;  // kept per part and frame, best first
  int min_found = 3;  // vertices that must be observed
  double confirm_factor = 2.0;  // eq. 1 search radius, in tolerances (before the least-squares fit)
  bool all_triangles = false;  // search every ranked triangle even when a full candidate exists
};

// Scratch reused across calls (one per thread).
struct PartWorkspace {
  std::vector<uint32_t> stamp;
  uint32_t current = 0;
  std::vector<int> mapping;
  std::vector<char> dropped;
  std::vector<uint8_t> match;
  std::vector<Eigen::Vector3d> part_pts, world_pts, position;
  std::vector<float> sx, sy, sz, d2;  // the points as float columns (nearest-point scans vectorise)
  // The columns are reloaded unless (points, n, epoch) match the last load. A caller that keeps
  // the point buffer across frames bumps epoch per frame (0: always reload).
  uint64_t epoch = 0, loaded_epoch = 0;
  const double* loaded_xyz = nullptr;
  int loaded_n = -1;
};

void SearchPart(const CompiledPart& part, const double* xyz, int n, const DistanceTable& table,
                const PartSearchOptions& options, PartWorkspace* ws, CandidateSet* out);

void SearchPartReference(const CompiledPart& part, const double* xyz, int n, const DistanceTable& table,
                         const PartSearchOptions& options, PartWorkspace* ws, CandidateSet* out);

// Temporal-prior search: vertices are looked up near prior * local (within radius_mm); returns
// true and adds one candidate when at least min_found vertices pass the same confirmation.
bool TrackPart(const CompiledPart& part, const RigidTransform& prior, double radius_mm, const double* xyz, int n,
               const PartSearchOptions& options, PartWorkspace* ws, CandidateSet* out);

}  // namespace ptm::label

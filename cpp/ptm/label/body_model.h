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
// joint has finite coordinates and a tolerance > 0; the learned noise model and pose priors
// below are either unknown (empty / zero) or well formed (see each field).
//
// Pose priors (learned by `ptmocap model fit`, used by the labeler's score), both in nats relative
// to a uniformly random orientation, so that "no prior" (kappa = 0) scores exactly 0:
//  * vertical of a part: u = R^T up, the lab's up direction in the part frame, is von Mises-Fisher
//    on the sphere with mean up_local and concentration up_kappa:
//        log p(u) - log(1 / 4 pi) = log(kappa / sinh kappa) + kappa * up_local . u
//  * relative rotation of a link: Q = M^T R_a^T R_b, with M = rel_rotation and theta the angle of
//    Q, is the isotropic matrix Fisher distribution on SO(3), density w.r.t. the Haar measure
//        log p(Q) = kappa * cos(theta) - log(I_0(kappa) - I_1(kappa)),   cos(theta) = (tr Q - 1) / 2
//    (I_n: modified Bessel functions). For a small angle it is a Gaussian of the rotation vector
//    with 1 / kappa its per-axis variance in rad^2.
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
  // Per-vertex noise model, mm (same order as `markers`; empty: unknown): the per-axis standard
  // deviation of the marker about the rigidly fitted part (skin motion + system noise), > 0.
  std::vector<double> marker_sigma_mm = {};
  // Per-vertex probability in [0, 1] that the marker is seen when the part is (empty: unknown).
  std::vector<double> marker_seen = {};
  // Prior of the lab's up direction in the part frame (von Mises-Fisher, see the top of the file):
  // mean direction (unit, or zero when up_kappa == 0) and concentration (>= 0; 0: no prior).
  Eigen::Vector3d up_local = Eigen::Vector3d::Zero();
  double up_kappa = 0.0;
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
  // Per-axis RMS gap of the two joint points in the fitting frames, mm (>= 0; 0: unknown).
  double sigma_mm = 0.0;
};

// Labeling element model link between two adjacent parts.
struct LinkModel {
  int part_a = -1;
  int part_b = -1;
  std::vector<LinkBand> bands;
  std::vector<LinkJoint> joints;  // optional
  // Prior of part_b's rotation relative to part_a's (matrix Fisher, see the top of the file):
  // mean R_a^T R_b as a unit quaternion (w, x, y, z), or zero when rel_kappa == 0; and its
  // concentration (>= 0; 0: no prior).
  Eigen::Vector4d rel_rotation = Eigen::Vector4d::Zero();
  double rel_kappa = 0.0;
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
  // The lab's up direction (unit) that the parts' vertical priors refer to; the labeler must be
  // fed points in this lab frame.
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();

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

// Log prior of a part's orientation from its vertical prior (nats relative to a uniform
// orientation; the vMF formula at the top of the file): 0 when part.up_kappa == 0.
// `up` is the lab's up direction (BodyModel::up), unit.
double PoseLogPrior(const PartModel& part, const Eigen::Matrix3d& world_from_part_R, const Eigen::Vector3d& up);

// Log prior of two linked parts' relative rotation (nats w.r.t. the Haar measure; the matrix
// Fisher formula at the top of the file): 0 when link.rel_kappa == 0. Ra and Rb are the
// world_from_part rotations of link.part_a and link.part_b.
double RelativeRotationLogPrior(const LinkModel& link, const Eigen::Matrix3d& Ra, const Eigen::Matrix3d& Rb);

// log(I_0(kappa) - I_1(kappa)), kappa >= 0: the normaliser of the matrix Fisher density above.
double LogMatrixFisherNormalizer(double kappa);

}  // namespace ptm::label

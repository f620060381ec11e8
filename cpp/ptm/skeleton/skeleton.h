// Skeletons and joint angles from labeled body parts (Kurihara et al. 2002, the fifth stage:
// joint angles that drove a humanoid robot and a CG character live).
//
// A Skeleton is a tree of bones over the rigid parts of a label::BodyModel, rooted at one part
// (the pelvis by default). Each bone is one part; its proximal joint is the link joint the model
// fit solved by SCoRE (Ehrig et al. 2006): a point fixed in both part frames. Each bone carries a
// segment frame fixed in its part (docs/skeleton.md, "Segment frames"), ISB-like: origin at the
// proximal joint centre, Y along the segment from the distal joint (or the markers' centroid, for
// a leaf) to the proximal one, or the reverse where that agrees better with the parent's Y in the
// mean pose (superior: a trunk above the pelvis), Z lateral: the hinge axis where a joint is 1-DOF (SARA, Ehrig et
// al. 2007), else the parent's Z carried by the link's mean relative rotation, X = Y x Z. Bone
// lengths (distance between a bone's joint centres) are fixed per subject by the model.
//
// Joint angles: the rotation of a bone's segment frame relative to its parent's,
//   parent_seg_from_seg = R_a(q0) R_b(q1) R_c(q2)     (intrinsic axes a, b, c; RotationSequence)
// by default Z-X-Y (flexion, adduction, axial rotation: the ISB joint coordinate system of Grood
// and Suntay for hip, knee, ankle, spine, elbow and wrist; Wu et al. 2002, 2005); the shoulder
// uses Y-X-Y. The root's angles are relative to the lab frame L (Y = the model's up, X = the lab
// axis most perpendicular to up, Z = X x Y). Gimbal lock (a Cardan middle angle at +-90 deg, a
// proper Euler one at 0 or 180) keeps the first angle of the previous frame and puts the whole
// remaining rotation in the third; the two equivalent solutions and every 2 pi shift are tried
// against the previous frame, so angles are continuous (no 360 deg jump).
//
// Missing parts: the parts not found in a frame are posed by a least-squares fit of the whole
// skeleton (Gauss-Newton, found parts held): link joints meet (weight 1 / joint sigma) and every
// joint touching a missing part keeps its previous frame's relative rotation (or, without one,
// the model's mean relative rotation). Their bones are flagged estimated. A group of missing
// parts linked to no found part is left invalid.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ptm/label/body_model.h"
#include "ptm/label/labeler.h"
#include "ptm/label/rigid_fit.h"

namespace ptm::skeleton {

// Intrinsic rotation sequence R = R_axes[0](q0) R_axes[1](q1) R_axes[2](q2), axes 0 = X, 1 = Y,
// 2 = Z; axes[0] != axes[1] != axes[2]. Cardan (three distinct axes) or proper Euler (first ==
// third).
struct RotationSequence {
  std::array<int, 3> axes = {2, 0, 1};  // Z-X-Y
  bool proper() const { return axes[0] == axes[2]; }
  std::string Name() const;  // "ZXY"
};
// Parses "ZXY", "YXY", ... (case-insensitive); throws std::invalid_argument naming `text`.
RotationSequence ParseSequence(const std::string& text);

Eigen::Matrix3d ComposeAngles(const Eigen::Vector3d& angles_rad, const RotationSequence& sequence);

struct AnglesResult {
  Eigen::Vector3d angles_rad = Eigen::Vector3d::Zero();
  bool gimbal = false;  // middle angle within the gimbal tolerance of the singular value
};
// The angles of R in `sequence`. Without `previous`: q1 in [-pi/2, pi/2] (Cardan) or [0, pi]
// (proper), q0, q2 in (-pi, pi]. With `previous`, every angle shifted by the multiple of 2 pi
// nearest it, and within 45 deg of the singular middle angle the other solution (q0 + pi,
// pi - q1, q2 + pi; proper: -q1) when it is nearer (a motion through gimbal lock stays
// continuous; far from it the principal branch returns); at gimbal lock q0 = previous q0.
AnglesResult DecomposeAngles(const Eigen::Matrix3d& R, const RotationSequence& sequence,
                             const Eigen::Vector3d* previous = nullptr, double gimbal_tolerance_rad = 1e-6);

enum class JointKind { kRoot, kBall, kHinge };

struct Bone {
  std::string name;  // the part's name
  int part = -1;  // index into BodyModel::parts
  int parent = -1;  // bone index; -1 for the root
  JointKind kind = JointKind::kBall;
  // Proximal joint centre in the parent part's frame and in this part's frame, mm (the link
  // joint; the root: the segment origin, the centroid of its child joints).
  Eigen::Vector3d joint_in_parent_part = Eigen::Vector3d::Zero();
  Eigen::Vector3d joint_in_part = Eigen::Vector3d::Zero();
  Eigen::Matrix3d part_from_segment = Eigen::Matrix3d::Identity();  // columns: segment X, Y, Z
  Eigen::Vector3d hinge_axis_in_part = Eigen::Vector3d::Zero();  // unit for kHinge, else zero
  RotationSequence sequence;
  // From the link: mean parent_part_from_part rotation (identity without a prior), and the
  // joint's per-axis sigma used by the missing-part fit, mm.
  Eigen::Matrix3d mean_parent_from_part = Eigen::Matrix3d::Identity();
  double joint_sigma_mm = 2.0;
  double rotation_sigma_rad = 0.0;  // 1 / sqrt(rel_kappa) of the link's prior; 0: no prior
  // This joint's position in the parent's segment frame (the BVH OFFSET), mm; zero for the root.
  Eigen::Vector3d offset_in_parent_segment = Eigen::Vector3d::Zero();
  double length_mm = 0.0;  // distance to the mean of its child joints (0 for a leaf)
};

struct Skeleton {
  std::vector<Bone> bones;  // parents before children; bones[0] is the root
  Eigen::Matrix3d world_from_lab = Eigen::Matrix3d::Identity();  // the lab frame L (columns X, Y, Z)
  int num_parts = 0;  // of the body model
  int num_bones() const { return static_cast<int>(bones.size()); }
  // -1 if no bone has that name.
  int FindBone(const std::string& name) const;
};

// A hinge axis fitted by SARA (Ehrig et al. 2007): the direction fixed in both part frames that
// the two parts' rotations map to the same world direction, R_a axis_a = R_b axis_b, least squares
// over frames: the right singular vector of the stacked [R_a, -R_b] with the smallest singular
// value. `ratio` = smallest / second smallest singular value: near 0 for a 1-DOF joint, near 1
// when the joint turns about every axis.
struct HingeAxis {
  Eigen::Vector3d axis_a = Eigen::Vector3d::Zero();  // unit, part_a frame
  Eigen::Vector3d axis_b = Eigen::Vector3d::Zero();  // unit, part_b frame
  double ratio = 1.0;
  int frames = 0;
};
// rot_a, rot_b: world_from_part rotations of the two parts, num_frames each (frames where both
// parts were found). nullopt with fewer than min_frames frames.
std::optional<HingeAxis> FitHingeAxis(const Eigen::Matrix3d* rot_a, const Eigen::Matrix3d* rot_b, int num_frames,
                                      int min_frames = 20);

struct SkeletonOptions {
  std::string root;  // part name; empty: "pelvis" if there is one, else the part with the most links
  // Hinge axes by child part name (the link's other part is its parent in the tree); the axis in
  // the link's part_a / part_b frames as fitted (FitHingeAxis on that link's two parts).
  std::vector<std::pair<std::string, HingeAxis>> hinges;
  // A given axis is used only when its SARA ratio is at most this (1: every given axis).
  double hinge_max_ratio = 1.0;
  std::string default_sequence = "ZXY";
  std::vector<std::pair<std::string, std::string>> sequences;  // bone name -> sequence
};

// Builds the tree from the model's links (every link must have a joint; parts reached by no
// jointed link from the root are left out). Throws std::invalid_argument naming the part or
// option when the root is unknown or the model has no jointed link.
Skeleton BuildSkeleton(const label::BodyModel& model, const SkeletonOptions& options = {});

// One part's pose as the labeler found it.
struct PartPose {
  bool found = false;
  label::RigidTransform world_from_part;
};

// The part poses of a labeled frame (LabelResult::parts, in body-model order), for Solve(): the
// live stage's input. `out` is resized to the parts; reusing it across frames does not allocate.
void PosesFromLabel(const label::LabelResult& result, std::vector<PartPose>* out);

struct BoneState {
  bool valid = false;  // has a pose (found, or estimated)
  bool estimated = false;  // its part was missing: posed by the whole-skeleton fit
  bool gimbal = false;
  Eigen::Matrix3d world_from_segment = Eigen::Matrix3d::Identity();
  // The joint centre chained down the tree with fixed bone lengths: the root's segment origin,
  // then parent joint + parent world_from_segment * offset_in_parent_segment, mm.
  Eigen::Vector3d joint_in_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d angles_rad = Eigen::Vector3d::Zero();  // relative to the parent (root: lab L)
};

struct SkeletonFrame {
  std::vector<BoneState> bones;
  int num_estimated = 0;
  int iterations = 0;  // Gauss-Newton iterations of the missing-part fit (0: none needed)
};

struct SolverOptions {
  int max_iterations = 10;
  // Per-axis sigma of a missing part's relative rotation about its previous frame's, rad
  // (about 6 deg per frame); without a previous frame the link's prior sigma 1 / sqrt(kappa).
  double continuity_sigma_rad = 0.1;
  double prior_sigma_rad = 0.5;  // when the link has no learned prior
  double gimbal_tolerance_rad = 1e-6;
};

// Joint angles frame by frame; keeps the previous frame for continuity (not thread-safe).
class SkeletonSolver {
 public:
  SkeletonSolver(Skeleton skeleton, SolverOptions options = {});
  const Skeleton& skeleton() const { return skeleton_; }
  void Reset();
  // poses: one per body-model part (skeleton().num_parts). Never throws.
  void Solve(const PartPose* poses, SkeletonFrame* out);

 private:
  bool FitMissing(std::vector<PartPose>* poses, std::vector<char>* estimated, int* iterations);
  Skeleton skeleton_;
  SolverOptions options_;
  std::vector<int> bone_of_part_;
  bool have_previous_ = false;
  SkeletonFrame previous_;
  std::vector<Eigen::Matrix3d> previous_relative_;  // per bone: parent_part_from_part
  std::vector<char> previous_relative_valid_;
};

}  // namespace ptm::skeleton

// A synthetic 15-segment body for the skeleton's tests and benchmark: pelvis, trunk, head, and
// upper arm, forearm, hand, thigh, shank, foot on each side, four markers per part, link joints
// exact (lab: X forward, Y left, Z up, mm), every part frame a random rotation of the lab's. Also
// the forward kinematics of a Skeleton: part poses from joint angles (the inverse of
// SkeletonSolver::Solve on found parts).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "ptm/label/body_model.h"
#include "ptm/skeleton/skeleton.h"

namespace ptm::skeleton {

// Seeded and deterministic. Knees and elbows are hinges about the lab's Y; their fitted axes are
// returned in `hinges` (ratio 0) for SkeletonOptions::hinges.
label::BodyModel MakeBody15(uint64_t seed, std::vector<std::pair<std::string, HingeAxis>>* hinges = nullptr);

// World_from_part of every body-model part (num_parts; parts outside the tree not found) for the
// root's segment origin `root_in_world` (mm) and per-bone angles (rad; the root's relative to
// the lab frame), each in its bone's sequence.
std::vector<PartPose> PosesFromAngles(const Skeleton& skeleton, const Eigen::Vector3d& root_in_world,
                                      const std::vector<Eigen::Vector3d>& angles_rad);

}  // namespace ptm::skeleton

// Shared helpers of the labeler tests (labeler_*_test.cc): scoring a result against a scene's
// truth, scene builders and the small two-part bodies (a thigh and a shank) most tests label.
// All positions in mm, in the thigh's frame unless moved.
#pragma once

#include <random>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "ptm/label/body_model.h"
#include "ptm/label/labeler.h"
#include "ptm/label/rigid_fit.h"
#include "ptm/label/scenes.h"

namespace ptm::label {

// Counts of one or more labeled frames against their truth (Accumulate).
struct Score {
  int visible = 0, correct = 0, wrong = 0, ghosts_labeled = 0;
  int findable = 0, findable_correct = 0;  // markers of parts with >= 3 visible markers
};
void Accumulate(const BodyModel& model, const Scene& s, const LabelResult& r, Score* score);

// The points as n x 3 contiguous doubles, the labeler's input.
std::vector<double> Flatten(const std::vector<Eigen::Vector3d>& pts);
// Moves every row of n x 3 points by t.
void RigidMove(std::vector<double>* xyz, const RigidTransform& t);

// A trial's rigid motion of the whole scene: a random rotation, `step` times the trial number on.
RigidTransform TrialMotion(std::mt19937_64& rng, int trial, const Eigen::Vector3d& step);
// The markers `seen` of `world` moved by t, among 2 ghosts, with 0.2 mm noise; the truth as
// indices into `world`.
Scene SeenScene(const std::vector<Eigen::Vector3d>& world, const std::vector<int>& seen, const RigidTransform& t,
                std::mt19937_64& rng);

// The asymmetric 4-marker thigh of the two-part scenes (markers 0-3, tolerance 3 mm).
PartModel Thigh(const std::string& name = "thigh");
// thigh {HIP, T1, T2, KNEE}, shank {KNEE, S1, S2, ANK}: KNEE is shared. EXTRA (marker 7) is in
// no part; no link and no extra bands yet (each test adds its own).
BodyModel SharedAndExtraModel();
// thigh (asymmetric, 4 markers) and an exactly isosceles 3-marker shank: turning the shank
// round its symmetry axis keeps every distance, so without a joint its two symmetric markers
// are ambiguous (left unlabeled). The knee joint, fixed in both frames, tells them apart.
BodyModel ThighAndIsoscelesShank(bool with_joint);
// The shank's pose in the thigh's frame: turned 0.5 rad about y at the knee (10, 60, -420).
RigidTransform KneeBentShank();
// ThighAndIsoscelesShank(false) with bands of +-8 mm on every thigh-shank pair, the shank at
// `shank` in the thigh's frame.
BodyModel ThighAndIsoscelesShankWithBands(const RigidTransform& shank);

}  // namespace ptm::label

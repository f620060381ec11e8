// Evidence from partly seen neighbours (partial_neighbours, partial_at_joints, chain_evidence).
#include "ptm/label/labeler.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "ptm/label/labeler_test_util.h"
#include "ptm/label/scenes.h"

namespace ptm::label {
namespace {

// The thigh at identity and the shank at `shank`: T1..T4, SA, SB, SC in the thigh's frame.
std::vector<Eigen::Vector3d> ThighShankWorld(const BodyModel& m, const RigidTransform& shank) {
  std::vector<Eigen::Vector3d> world;
  for (int k = 0; k < 4; ++k) world.push_back(m.parts[0].local_mm[k]);
  for (int k = 0; k < 3; ++k) world.push_back(shank * m.parts[1].local_mm[k]);
  return world;
}

// How far the shank with SB and SC swapped puts some T3/T4 band out, mm.
double SwapGap(const std::vector<Eigen::Vector3d>& world) {
  double gap = 0;
  for (int t : {2, 3}) gap = std::max(gap, std::abs((world[t] - world[5]).norm() - (world[t] - world[6]).norm()));
  return gap;
}

// A chain: the thigh of ThighAndIsoscelesShank (found), a 3-marker shank with one marker in
// view, and the isosceles cluster as a foot jointed to the shank off its symmetry axis.
BodyModel ThighShankIsoscelesFoot() {
  BodyModel m;
  m.marker_names = {"T1", "T2", "T3", "T4", "S1", "S2", "S3", "FA", "FB", "FC"};
  m.parts.push_back(Thigh());
  m.parts.push_back({"shank", {4, 5, 6}, {{0, 0, -100}, {50, 10, -200}, {-30, 20, -300}}, 3.0, {}});
  m.parts.push_back({"foot", {7, 8, 9}, {{0, 0, -100}, {40, 0, -250}, {-40, 0, -250}}, 3.0, {}});
  LinkModel knee{0, 1, {}, {}}, ankle{1, 2, {}, {}};
  knee.joints.push_back({Eigen::Vector3d(10, 60, -420), Eigen::Vector3d(0, 60, 0), 10.0});
  ankle.joints.push_back({Eigen::Vector3d(0, 40, -420), Eigen::Vector3d(0, 60, 0), 10.0});
  m.links.push_back(knee);
  m.links.push_back(ankle);
  return m;
}

TEST(Labeler, AChainOfJointsResolvesALoneClusterBesideOneMarkerOfItsNeighbour) {
  const BodyModel m = ThighShankIsoscelesFoot();
  // The shank turned 0.5 rad about y at the knee, the foot 0.8 rad about x at the ankle.
  const RigidTransform shank = KneeBentShank();
  RigidTransform foot_in_shank;
  foot_in_shank.rotation = Eigen::AngleAxisd(0.8, Eigen::Vector3d::UnitX()).toRotationMatrix();
  foot_in_shank.translation = Eigen::Vector3d(0, 40, -420) - foot_in_shank.rotation * Eigen::Vector3d(0, 60, 0);
  RigidTransform foot;
  foot.rotation = shank.rotation * foot_in_shank.rotation;
  foot.translation = shank * foot_in_shank.translation;
  std::vector<Eigen::Vector3d> world;  // T1..T4, S2 (the shank's one marker in view), FA, FB, FC
  for (int k = 0; k < 4; ++k) world.push_back(m.parts[0].local_mm[k]);
  world.push_back(shank * m.parts[1].local_mm[1]);
  for (int k = 0; k < 3; ++k) world.push_back(foot * m.parts[2].local_mm[k]);
  LabelerOptions off;
  off.chain_evidence = false;
  Labeler lab(m, {}), lab_off(m, off);
  std::mt19937_64 rng(41);
  for (int trial = 0; trial < 20; ++trial) {
    const RigidTransform t = TrialMotion(rng, trial, Eigen::Vector3d(100.0, -50.0, 10.0));
    auto scene_of = [&](bool with_s2) {
      std::vector<Eigen::Vector3d> moved;
      for (size_t k = 0; k < world.size(); ++k)
        if (with_s2 || k != 4) moved.push_back(t * world[k]);
      return MakeScene(moved, rng, 0.0, 0, 0.1);
    };
    // truth indices: 0-3 thigh, then S2 (4) and the foot (5-7) with S2, or the foot (4-6) without.
    const Scene s = scene_of(true);
    const LabelResult a = lab.Label(s.xyz.data(), s.num_points());
    const LabelResult b = lab_off.Label(s.xyz.data(), s.num_points());
    ASSERT_TRUE(a.parts[2].found && a.parts[2].isolated) << "trial " << trial;
    for (int k = 0; k < s.num_points(); ++k) {
      const int id = s.truth[k];
      const int marker = id < 4 ? id : id == 4 ? 5 : id + 2;  // T1..T4, S2, FA, FB, FC
      // The chain labels the foot; S2 alone labels nothing (too few for the shank).
      EXPECT_EQ(a.assignment[k], id == 4 ? -1 : marker) << "trial " << trial << " point of " << m.marker_names[marker];
      // Without it, FB and FC (turned round, the same distances) stay unlabeled.
      EXPECT_EQ(b.assignment[k], id == 4 || id >= 6 ? -1 : marker) << "trial " << trial;
    }
    // No marker of the shank in view: no chain.
    const Scene none = scene_of(false);
    const LabelResult c = lab.Label(none.xyz.data(), none.num_points());
    for (int k = 0; k < none.num_points(); ++k) {
      const int id = none.truth[k];
      const int marker = id < 4 ? id : id + 3;
      EXPECT_EQ(c.assignment[k], id >= 5 ? -1 : marker) << "trial " << trial;
    }
  }
}

TEST(Labeler, APartlySeenNeighbourResolvesALoneCluster) {
  // The isosceles shank alone (SB and SC swapped fit as well) beside two thigh markers, too few
  // for the thigh to be found: where those two points lie against the link bands tells the
  // shank's two labelings apart. No joint; bands of +-8 mm on every thigh-shank pair.
  const RigidTransform shank = KneeBentShank();
  BodyModel m = ThighAndIsoscelesShankWithBands(shank);
  const std::vector<Eigen::Vector3d> world = ThighShankWorld(m, shank);  // T1..T4, SA, SB, SC
  // The swapped shank puts some band 8 mm or more out (else this scene could not tell them apart).
  const double swap_gap = SwapGap(world);
  ASSERT_GT(swap_gap, 16.0);
  // Bands wide enough for both labelings: the evidence is there for either, and breaks no tie.
  BodyModel wide = m;
  for (LinkBand& b : wide.links[0].bands) b.min_mm -= swap_gap + 2.0, b.max_mm += swap_gap + 2.0;
  LabelerOptions off;
  off.partial_neighbours = false;
  LabelerOptions ref;
  ref.method = Method::kReference;
  Labeler lab(m, {}), lab_off(m, off), lab_ref(m, ref), lab_wide(wide, {});
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    const RigidTransform t = TrialMotion(rng, trial, Eigen::Vector3d(100.0, -50.0, 30.0));
    // Seen: T3, T4 (the thigh's knee end) and the shank; in odd trials T3 and T4 are 30 mm off
    // where the bands put them.
    const Eigen::Vector3d off_bands = trial % 2 ? Eigen::Vector3d(0, 0, 30) : Eigen::Vector3d::Zero();
    std::vector<Eigen::Vector3d> shifted = world;
    for (int k : {2, 3}) shifted[k] += off_bands;
    const Scene s = SeenScene(shifted, {2, 3, 4, 5, 6}, t, rng);
    const LabelResult a = lab.Label(s.xyz.data(), s.num_points());
    const LabelResult b = lab_off.Label(s.xyz.data(), s.num_points());
    const LabelResult c = lab_ref.Label(s.xyz.data(), s.num_points());
    const LabelResult w = lab_wide.Label(s.xyz.data(), s.num_points());
    // Wide bands: with T3 and T4 where they belong, both labelings have the evidence (a tie left
    // unlabeled); 30 mm off, only the right one may keep it.
    if (trial % 2 == 0) {
      EXPECT_EQ(w.assignment, b.assignment) << "trial " << trial;
    }
    for (int k = 0; k < s.num_points(); ++k) {
      if (w.assignment[k] >= 0) {
        EXPECT_EQ(w.assignment[k], s.truth[k]) << "trial " << trial << " point " << k;
      }
    }
    EXPECT_FALSE(a.parts[0].found) << "trial " << trial;
    ASSERT_TRUE(a.parts[1].found && a.parts[1].isolated) << "trial " << trial;
    EXPECT_EQ(a.parts[1].partly_seen_neighbour, trial % 2 == 0) << "trial " << trial;
    EXPECT_FALSE(b.parts[1].partly_seen_neighbour) << "trial " << trial;
    EXPECT_EQ(c.assignment, a.assignment) << "trial " << trial;
    for (int k = 0; k < s.num_points(); ++k) {
      const int id = s.truth[k];
      EXPECT_EQ(b.assignment[k], id == 4 ? 4 : -1) << "trial " << trial << " point " << k;  // SB, SC ambiguous
      if (trial % 2 == 0) {
        EXPECT_EQ(a.assignment[k], id >= 4 ? id : -1) << "trial " << trial << " point " << k;
      } else {
        EXPECT_EQ(a.assignment[k], b.assignment[k]) << "trial " << trial << " point " << k;
      }
    }
  }
}

TEST(Labeler, TwoPartlySeenNeighboursOutweighOne) {
  // The lone isosceles shank beside two thigh markers, with bands so wide that both of its
  // labelings have them (a tie on its own: SB and SC unlabeled), and beside two markers of a
  // foot below it on SB's side, with bands of +-8 mm that only the right labeling meets. Seen by
  // two neighbours the right labeling outweighs the swapped one, seen by one
  // (kEvidenceTwoNeighbours), whichever of the two the search chose by residuals; without the
  // foot's markers the tie stays.
  const RigidTransform shank = KneeBentShank();
  BodyModel m = ThighAndIsoscelesShankWithBands(shank);
  std::vector<Eigen::Vector3d> world = ThighShankWorld(m, shank);  // T1..T4, SA, SB, SC
  const double swap_gap = SwapGap(world);
  for (LinkBand& b : m.links[0].bands) b.min_mm -= swap_gap + 2.0, b.max_mm += swap_gap + 2.0;
  PartModel foot{"foot", {7, 8, 9}, {}, 3.0, {}};
  for (const Eigen::Vector3d& x : {Eigen::Vector3d(70, 0, -330), Eigen::Vector3d(100, 40, -380),
                                   Eigen::Vector3d(60, -50, -400)})
    foot.local_mm.push_back(shank * x);  // the foot's frame: the thigh's
  m.marker_names.insert(m.marker_names.end(), {"F1", "F2", "F3"});
  m.parts.push_back(foot);
  world.insert(world.end(), foot.local_mm.begin(), foot.local_mm.end());
  LinkModel ankle{1, 2, {}, {}};
  double foot_gap = 0;  // how far the swapped shank puts a shank-foot band out
  for (int sv = 4; sv < 7; ++sv)
    for (int f = 7; f < 10; ++f) {
      const double d = (world[sv] - world[f]).norm();
      ankle.bands.push_back({sv, f, d - 8.0, d + 8.0});
      if (sv > 4 && f < 9) foot_gap = std::max(foot_gap, std::abs(d - (world[sv == 5 ? 6 : 5] - world[f]).norm()));
    }
  m.links.push_back(ankle);
  m.Check();
  ASSERT_GT(foot_gap, 16.0);
  Labeler lab(m, {});
  std::mt19937_64 rng(37);
  int turned = 0;  // trials whose search chose the swapped labeling first
  for (int trial = 0; trial < 20; ++trial) {
    const RigidTransform t = TrialMotion(rng, trial, Eigen::Vector3d(90.0, -40.0, 25.0));
    for (const bool feet : {true, false}) {
      std::vector<int> seen = {2, 3, 4, 5, 6};
      if (feet) seen.insert(seen.end(), {7, 8});
      const Scene s = SeenScene(world, seen, t, rng);
      const LabelResult a = lab.Label(s.xyz.data(), s.num_points());
      const std::string what = "trial " + std::to_string(trial) + (feet ? " with" : " without") + " the foot";
      ASSERT_TRUE(a.parts[1].found && a.parts[1].isolated && !a.parts[0].found && !a.parts[2].found) << what;
      EXPECT_TRUE(a.parts[1].partly_seen_neighbour) << what;
      for (int k = 0; k < s.num_points(); ++k) {
        const int id = s.truth[k];
        const bool shank_marker = id >= 4 && id <= 6;
        EXPECT_EQ(a.assignment[k], feet ? (shank_marker ? id : -1) : (id == 4 ? 4 : -1)) << what << " point " << k;
      }
      if (feet) {
        // The best fit (candidates come best first) put SB on SC's point.
        const std::vector<Labeler::CandidateInfo> best = lab.LastCandidates()[1];
        turned += !best.empty() && best[0].rows[1] >= 0 && s.truth[best[0].rows[1]] == 6;
      }
    }
  }
  EXPECT_GT(turned, 0);  // the switch to the better-supported labeling was exercised
}

TEST(Labeler, PartialEvidenceAtTheJointBreaksADistanceTie) {
  // As above, but with bands so wide that both labelings of the lone shank have two points where
  // the thigh's markers may be (a tie by distances), and the knee joint. The joint placed by the
  // swapped shank is 120 mm off, so T3 and T4 are at their distances from it only for the right
  // labeling: partial_at_joints breaks the tie, and without it SB and SC stay unlabeled.
  const RigidTransform shank = KneeBentShank();
  BodyModel m = ThighAndIsoscelesShankWithBands(shank);
  const std::vector<Eigen::Vector3d> world = ThighShankWorld(m, shank);  // T1..T4, SA, SB, SC
  const double swap_gap = SwapGap(world);
  for (LinkBand& b : m.links[0].bands) b.min_mm -= swap_gap + 2.0, b.max_mm += swap_gap + 2.0;
  const LinkJoint knee_joint = ThighAndIsoscelesShank(true).links[0].joints[0];
  m.links[0].joints.push_back(knee_joint);
  // The swapped shank's joint: the shank turned 180 deg about its symmetry axis (through SA,
  // between SB and SC). T3 or T4 must be further from it than the tolerances allow.
  const Eigen::Vector3d axis = (shank * Eigen::Vector3d(0, 0, -100) - shank * Eigen::Vector3d(0, 0, -250)).normalized();
  const Eigen::Vector3d sa = shank * Eigen::Vector3d(0, 0, -100);
  const Eigen::Vector3d knee = knee_joint.local_a;
  const Eigen::Vector3d swapped_knee = sa + Eigen::AngleAxisd(M_PI, axis) * (knee - sa);
  double joint_gap = 0;
  for (int t : {2, 3}) joint_gap = std::max(joint_gap, std::abs((world[t] - knee).norm() - (world[t] - swapped_knee).norm()));
  ASSERT_GT(joint_gap, 2 * (knee_joint.tolerance_mm + 3.0));
  LabelerOptions on, off;
  on.partial_at_joints = true;
  off.partial_at_joints = false;
  Labeler lab_on(m, on), lab_off(m, off);
  std::mt19937_64 rng(6);
  const std::vector<int> seen = {2, 3, 4, 5, 6};
  for (int trial = 0; trial < 20; ++trial) {
    const RigidTransform t = TrialMotion(rng, trial, Eigen::Vector3d(100.0, -50.0, 30.0));
    const Scene s = SeenScene(world, seen, t, rng);
    const LabelResult a = lab_on.Label(s.xyz.data(), s.num_points());
    const LabelResult b = lab_off.Label(s.xyz.data(), s.num_points());
    ASSERT_TRUE(a.parts[1].found && a.parts[1].isolated) << "trial " << trial;
    EXPECT_TRUE(a.parts[1].partly_seen_neighbour) << "trial " << trial;
    for (int k = 0; k < s.num_points(); ++k) {
      const int id = s.truth[k];
      EXPECT_EQ(a.assignment[k], id >= 4 ? id : -1) << "trial " << trial << " point " << k;
      EXPECT_EQ(b.assignment[k], id == 4 ? 4 : -1) << "trial " << trial << " point " << k;  // the tie
    }
  }
}

}  // namespace
}  // namespace ptm::label

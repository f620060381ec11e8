// Continuity: ambiguous parts labeled as a recent frame had them, also across parts.
#include "ptm/label/labeler.h"

#include <algorithm>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "ptm/label/labeler_test_util.h"
#include "ptm/label/scenes.h"

namespace ptm::label {
namespace {

TEST(Labeler, ContinuityAcrossPartsKeepsAClusterFromTheCongruentPlate) {
  // Two near-congruent plates: Q (jointed to the anchor A) and P (jointed to B, never seen; its
  // third marker 3 mm further out). Seen with A, Q's points are Q's. Alone, they fit P better
  // and Q within the ambiguity margin: P is chosen and ambiguous, unlabeled. The prior put Q on
  // those points: continuity across parts labels them Q.
  BodyModel m;
  m.marker_names = {"A1", "A2", "A3", "A4", "Q1", "Q2", "Q3", "P1", "P2", "P3", "B1", "B2", "B3"};
  m.parts.push_back(Thigh("A"));
  m.parts.push_back({"Q", {4, 5, 6}, {{0, 0, 0}, {120, 0, 0}, {30, 80, 0}}, 5.0, {}});
  m.parts.push_back({"P", {7, 8, 9}, {{0, 0, 0}, {120, 0, 0}, {30, 83, 0}}, 5.0, {}});
  m.parts.push_back({"B", {10, 11, 12}, {{0, 0, 0}, {90, 20, 0}, {-20, 70, 10}}, 3.0, {}});
  LinkModel aq{0, 1, {}, {}}, bp{3, 2, {}, {}};
  aq.joints.push_back({Eigen::Vector3d(10, 60, -420), Eigen::Vector3d(60, 40, 50), 10.0});
  bp.joints.push_back({Eigen::Vector3d(0, 0, -100), Eigen::Vector3d(60, 40, 50), 10.0});
  m.links.push_back(aq);
  m.links.push_back(bp);
  // Q placed at the knee: Q's joint point on A's.
  RigidTransform q_pose;
  q_pose.rotation = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  q_pose.translation = Eigen::Vector3d(10, 60, -420) - q_pose.rotation * Eigen::Vector3d(60, 40, 50);
  std::vector<double> with_a, alone;
  for (int k = 0; k < 4; ++k) with_a.insert(with_a.end(), {m.parts[0].local_mm[k](0), m.parts[0].local_mm[k](1), m.parts[0].local_mm[k](2)});
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d q = q_pose * m.parts[1].local_mm[k];
    with_a.insert(with_a.end(), {q(0), q(1), q(2)});
    const Eigen::Vector3d p = q_pose * m.parts[2].local_mm[k] + Eigen::Vector3d(1, 0, 0);  // P-shaped, 1 mm on
    alone.insert(alone.end(), {p(0), p(1), p(2)});
  }
  LabelerOptions on, off;
  off.continuity_across_parts = false;
  Labeler lab(m, on), lab_off(m, off);
  const LabelResult first = lab.Label(with_a.data(), 7);
  ASSERT_EQ(first.assignment, (std::vector<int>{0, 1, 2, 3, 4, 5, 6}));
  ASSERT_TRUE(first.parts[1].found && !first.parts[1].isolated && first.parts[1].num_ambiguous == 0);
  // Alone, without a prior: P is chosen on Q's points, ambiguous.
  const LabelResult cold = lab.Label(alone.data(), 3);
  ASSERT_TRUE(cold.parts[2].found && cold.parts[2].num_ambiguous > 0) << "the case under test";
  EXPECT_EQ(cold.assignment, (std::vector<int>{-1, -1, -1}));
  // The prior saw Q there (its track lost: continuity, not tracking, is under test).
  LabelResult prior = first;
  for (PartResult& pr : prior.parts) pr.trackable = false;
  const LabelResult b = lab.Label(alone.data(), 3, &prior);
  EXPECT_EQ(b.assignment, (std::vector<int>{4, 5, 6}));
  EXPECT_TRUE(b.parts[1].found && b.parts[1].continued && !b.parts[2].found);
  EXPECT_EQ(lab_off.Label(alone.data(), 3, &prior).assignment, (std::vector<int>{-1, -1, -1}));
  // A prior with Q elsewhere (30 mm off) continues nothing.
  LabelResult moved = prior;
  moved.parts[1].continuity_pose.translation += Eigen::Vector3d(0, 30, 0);
  EXPECT_EQ(lab.Label(alone.data(), 3, &moved).assignment, (std::vector<int>{-1, -1, -1}));
}

TEST(Labeler, ContinuityKeepsALoneClusterLabeledAsThePriorHadIt) {
  // The isosceles shank, alone but for two thigh markers (a partly seen neighbour: labeled, yet
  // a lone triangle, so not tracked), then walks on with no thigh marker in view: in a frame of
  // its own, SB and SC swapped fit as well (left unlabeled). With continuity_anchored = false,
  // the one mapping whose points lie where the prior put SA, SB and SC (within 25 mm) keeps the
  // labels: through a gap of up to continuity_coast_frames (here 3) frames of too few markers,
  // not after a longer one, nor after a jump beyond the gate. Which mapping the frame's own search picked
  // varies with the pose: both cases (the prior agreeing, the prior turning the part round) are
  // met. Anchored (continuity_anchored = true) a lone triangle's label is no origin: nothing is
  // continued.
  const RigidTransform shank0 = KneeBentShank();
  const BodyModel m = ThighAndIsoscelesShankWithBands(shank0);
  LabelerOptions off, lone, anchored;
  off.continuity = false;
  lone.continuity_anchored = false;
  lone.continuity_coast_frames = 3;
  anchored.continuity_anchored = true;
  Labeler lab(m, lone), lab_off(m, off), lab_anchored(m, anchored);
  std::mt19937_64 rng(9);
  int agreed = 0, turned = 0;
  for (int trial = 0; trial < 12; ++trial) {
    RigidTransform world;
    world.rotation = RandomRotation(rng);
    world.translation = Eigen::Vector3d(trial * 100.0, -50.0 * trial, 30.0 * trial);
    RigidTransform truth;  // the shank's pose in the last frame made
    // Frame f: the leg 1 mm and 0.25 degree further on per frame (the shank 3-4 mm), extra_mm
    // more at once; `seen` of the shank's markers, T3 and T4 if `thigh`, and 2 ghosts.
    auto frame = [&](int f, const std::vector<int>& seen, bool thigh, double extra_mm) {
      RigidTransform leg;
      leg.rotation = world.rotation * Eigen::AngleAxisd(f * 0.0044, Eigen::Vector3d::UnitX()).toRotationMatrix();
      leg.translation = world.rotation * Eigen::Vector3d(0, 1.0 * f + extra_mm, 0) + world.translation;
      truth.rotation = leg.rotation * shank0.rotation;
      truth.translation = leg.rotation * shank0.translation + leg.translation;
      std::vector<Eigen::Vector3d> pts;
      std::vector<int> ids;
      if (thigh)
        for (int k : {2, 3}) pts.push_back(leg * m.parts[0].local_mm[k]), ids.push_back(k);
      for (int v : seen) pts.push_back(truth * m.parts[1].local_mm[v]), ids.push_back(4 + v);
      Scene s = MakeScene(pts, rng, 0.0, 2, 0.2);
      for (int& id : s.truth)
        if (id >= 0) id = ids[id];
      return s;
    };
    LabelResult prev, prev_off, prev_anchored;
    auto step = [&](const Scene& s, bool expect_continued, const char* what) {
      const LabelResult a = lab.Label(s.xyz.data(), s.num_points(), &prev);
      const LabelResult b = lab_off.Label(s.xyz.data(), s.num_points(), &prev_off);
      const LabelResult c = lab_anchored.Label(s.xyz.data(), s.num_points(), &prev_anchored);
      prev = a;
      prev_off = b;
      prev_anchored = c;
      EXPECT_EQ(c.assignment, b.assignment) << what << " trial " << trial;
      EXPECT_FALSE(c.parts[1].continued) << what << " trial " << trial;
      const bool thigh = std::count_if(s.truth.begin(), s.truth.end(), [](int id) { return id == 2; }) > 0;
      const bool complete = std::count_if(s.truth.begin(), s.truth.end(), [](int id) { return id >= 4; }) == 3;
      EXPECT_FALSE(a.parts[0].found || a.parts[1].tracked || b.parts[1].tracked) << what << " trial " << trial;
      if (thigh) {
        // Labeled through the partly seen thigh, not from the prior.
        EXPECT_TRUE(a.parts[1].partly_seen_neighbour && !a.parts[1].continued) << what << " trial " << trial;
        EXPECT_EQ(a.assignment, b.assignment) << what << " trial " << trial;
        for (int k = 0; k < s.num_points(); ++k) {
          EXPECT_EQ(a.assignment[k], s.truth[k] >= 4 ? s.truth[k] : -1) << what << " trial " << trial << " point " << k;
        }
        return;
      }
      if (!complete) return;
      EXPECT_EQ(a.parts[1].continued, expect_continued) << what << " trial " << trial;
      EXPECT_FALSE(b.parts[1].continued) << what << " trial " << trial;
      for (int k = 0; k < s.num_points(); ++k) {
        const int id = s.truth[k];
        // Without the prior SB and SC stay unlabeled; with it, labeled right or not at all.
        EXPECT_EQ(b.assignment[k], id == 4 ? 4 : -1) << what << " trial " << trial << " point " << k;
        EXPECT_EQ(a.assignment[k], expect_continued ? (id >= 4 ? id : -1) : b.assignment[k])
            << what << " trial " << trial << " point " << k;
      }
      if (expect_continued && b.parts[1].found) {
        // The pose this frame's own search chose: the right mapping, or the turned-round one.
        const double angle = Eigen::AngleAxisd(b.parts[1].world_from_part.rotation * truth.rotation.transpose()).angle();
        ++(angle < 0.2 ? agreed : turned);
      }
    };
    int f = 0;
    step(frame(f++, {0, 1, 2}, true, 0), false, "beside T3 and T4");
    for (int k = 0; k < 6; ++k) step(frame(f++, {0, 1, 2}, false, 0), true, "alone");
    for (int k = 0; k < 3; ++k) step(frame(f++, {0, 1}, false, 0), false, "two markers");
    step(frame(f++, {0, 1, 2}, false, 0), true, "after a gap of 3 frames");
    for (int k = 0; k < 4; ++k) step(frame(f++, {0, 2}, false, 0), false, "two markers");
    step(frame(f++, {0, 1, 2}, false, 0), false, "after a gap of 4 frames");
    step(frame(f++, {0, 1, 2}, true, 0), false, "beside T3 and T4");
    step(frame(f++, {0, 1, 2}, false, 0), true, "alone");
    step(frame(f++, {0, 1, 2}, false, 60.0), false, "60 mm on at once");
  }
  EXPECT_GT(agreed, 0);
  EXPECT_GT(turned, 0);
}

TEST(Labeler, ContinuityCarriesTheMotionThroughAGap) {
  // The leg walks on at 12 mm a frame: two frames whole (the shank corroborated by the thigh,
  // and moving), four with only two shank markers in view (its track coasts 3 frames and is
  // lost), then the isosceles shank alone, where SB and SC swapped fit as well. The shank is
  // 60 mm on from where it was last labeled: its motion carried on through the gap puts it
  // there, so continuity (remembered for continuity_coast_frames = 6) keeps its labels.
  // Remembered for 3 frames, or without the motion (predict_motion = false), it does not.
  const RigidTransform shank0 = KneeBentShank();
  const BodyModel m = ThighAndIsoscelesShankWithBands(shank0);
  LabelerOptions dflt, short_memory, standing;
  short_memory.continuity_coast_frames = 3;
  standing.predict_motion = false;
  ASSERT_EQ(dflt.continuity_coast_frames, 6);
  ASSERT_GT(dflt.track_coast_frames, 0);
  ASSERT_LT(dflt.track_coast_frames, 4);  // the track is lost before the last frame
  std::mt19937_64 rng(23);
  for (int trial = 0; trial < 12; ++trial) {
    Labeler lab(m, dflt), lab_short(m, short_memory), lab_standing(m, standing);
    RigidTransform world;
    world.rotation = RandomRotation(rng);
    world.translation = Eigen::Vector3d(60.0 * trial, -20.0 * trial, 15.0 * trial);
    const Eigen::Vector3d step = world.rotation * Eigen::Vector3d(12.0, 0, 0);
    LabelResult a, b, c;
    for (int f = 0; f < 7; ++f) {
      RigidTransform leg = world;
      leg.translation += f * step;
      std::vector<Eigen::Vector3d> pts;
      std::vector<int> ids;
      if (f < 2)
        for (int k = 0; k < 4; ++k) pts.push_back(leg * m.parts[0].local_mm[k]), ids.push_back(k);
      for (int v : f < 2 || f == 6 ? std::vector<int>{0, 1, 2} : std::vector<int>{0, 1})
        pts.push_back(leg * (shank0 * m.parts[1].local_mm[v])), ids.push_back(4 + v);
      const bool gap = f >= 2 && f < 6;
      Scene s = MakeScene(pts, rng, 0.0, gap ? 0 : 2, 0.2);  // in the gap no ghost completes a track
      for (int& id : s.truth)
        if (id >= 0) id = ids[id];
      a = lab.Label(s.xyz.data(), s.num_points(), f > 0 ? &a : nullptr);
      b = lab_short.Label(s.xyz.data(), s.num_points(), f > 0 ? &b : nullptr);
      c = lab_standing.Label(s.xyz.data(), s.num_points(), f > 0 ? &c : nullptr);
      if (f == 1) {
        ASSERT_TRUE(a.parts[1].found && !a.parts[1].isolated && a.parts[1].has_motion) << "trial " << trial;
        const Eigen::Vector3d sa = (leg * (shank0 * m.parts[1].local_mm[0])) - step;  // SA in frame 0
        EXPECT_LT((a.parts[1].motion * sa - (sa + step)).norm(), 1.0) << "trial " << trial;
      }
      if (gap) {
        ASSERT_FALSE(a.parts[1].found) << "trial " << trial << " frame " << f;
        EXPECT_EQ(a.parts[1].continuity_age, f - 1) << "trial " << trial << " frame " << f;
      }
      if (f < 6) continue;
      ASSERT_TRUE(a.parts[1].found && a.parts[1].isolated && !a.parts[1].tracked) << "trial " << trial;
      EXPECT_TRUE(a.parts[1].continued) << "trial " << trial;
      EXPECT_FALSE(b.parts[1].continued) << "trial " << trial;
      EXPECT_FALSE(c.parts[1].continued) << "trial " << trial;
      for (int k = 0; k < s.num_points(); ++k) {
        const int id = s.truth[k];
        EXPECT_EQ(a.assignment[k], id >= 4 ? id : -1) << "trial " << trial << " point " << k;
        EXPECT_EQ(b.assignment[k], id == 4 ? 4 : -1) << "trial " << trial << " point " << k;  // SB, SC ambiguous
        EXPECT_EQ(c.assignment[k], id == 4 ? 4 : -1) << "trial " << trial << " point " << k;
      }
    }
  }
}

TEST(Labeler, ContinuityCarriesACorroboratedLabel) {
  // The isosceles shank labeled beside the whole thigh (corroborated by the links), its track
  // not kept (as when the whole-body check drops a tracked candidate), then alone for three
  // frames: anchored (continuity_anchored), as by default, each takes the labels the one before
  // had, so SB and SC stay labeled, right; without continuity they are unlabeled.
  const RigidTransform shank0 = KneeBentShank();
  const BodyModel m = ThighAndIsoscelesShankWithBands(shank0);
  LabelerOptions off, anchored;
  off.continuity = false;
  anchored.continuity_anchored = true;
  Labeler lab(m, anchored), lab_off(m, off);
  std::mt19937_64 rng(17);
  for (int trial = 0; trial < 12; ++trial) {
    RigidTransform world;
    world.rotation = RandomRotation(rng);
    world.translation = Eigen::Vector3d(-80.0 * trial, 40.0 * trial, 10.0 * trial);
    LabelResult prev, prev_off;
    for (int f = 0; f < 4; ++f) {
      RigidTransform leg = world;
      leg.translation += world.rotation * Eigen::Vector3d(2.0 * f, 0, 0);
      std::vector<Eigen::Vector3d> pts;
      std::vector<int> ids;
      if (f == 0)
        for (int k = 0; k < 4; ++k) pts.push_back(leg * m.parts[0].local_mm[k]), ids.push_back(k);
      for (int v = 0; v < 3; ++v) pts.push_back(leg * (shank0 * m.parts[1].local_mm[v])), ids.push_back(4 + v);
      Scene s = MakeScene(pts, rng, 0.0, 2, 0.2);
      for (int& id : s.truth)
        if (id >= 0) id = ids[id];
      const LabelResult a = lab.Label(s.xyz.data(), s.num_points(), f > 0 ? &prev : nullptr);
      const LabelResult b = lab_off.Label(s.xyz.data(), s.num_points(), f > 0 ? &prev_off : nullptr);
      ASSERT_TRUE(a.parts[1].found) << "trial " << trial << " frame " << f;
      EXPECT_FALSE(a.parts[1].tracked) << "trial " << trial << " frame " << f;
      EXPECT_EQ(a.parts[1].continued, f > 0) << "trial " << trial << " frame " << f;
      for (int k = 0; k < s.num_points(); ++k) {
        const int id = s.truth[k];
        EXPECT_EQ(a.assignment[k], f == 0 ? id : (id >= 4 ? id : -1)) << "trial " << trial << " frame " << f;
        if (f > 0) {
          EXPECT_EQ(b.assignment[k], id == 4 ? 4 : -1) << "trial " << trial << " frame " << f;
        }
      }
      prev = a;
      prev_off = b;
      if (f == 0) {
        ASSERT_FALSE(prev.parts[1].isolated);
        prev.parts[1].trackable = prev_off.parts[1].trackable = false;  // the track not kept
      }
    }
  }
}

}  // namespace
}  // namespace ptm::label

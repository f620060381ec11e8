// Isolated parts and lone triangles: isolated_min_found and the rms caps.
#include "ptm/label/labeler.h"

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "ptm/label/labeler_test_util.h"
#include "ptm/label/scenes.h"

namespace ptm::label {
namespace {

// A 4-marker thigh and a 3-marker shank joined by a knee joint (the lone-triangle tests).
BodyModel ThighAndShank(std::vector<Eigen::Vector3d> shank_local = {{20, 20, -80}, {-30, 10, -180}, {10, -25, -300}},
                        double shank_tolerance_mm = 3.0) {
  BodyModel m;
  m.marker_names = {"T0", "T1", "T2", "T3", "S0", "S1", "S2"};
  m.parts.push_back(Thigh());
  m.parts.push_back({"shank", {4, 5, 6}, std::move(shank_local), shank_tolerance_mm, {}});
  m.links.push_back({0, 1, {}, {{Eigen::Vector3d(0, 0, -420), Eigen::Vector3d::Zero(), 10.0}}});
  return m;
}

// The points with the first pushed `mm` further from their centroid (a loose fit, in the plane).
std::vector<Eigen::Vector3d> PushedOut(std::vector<Eigen::Vector3d> pts, double mm) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : pts) centroid += p;
  centroid /= static_cast<double>(pts.size());
  pts[0] += mm * (pts[0] - centroid).normalized();
  return pts;
}

// The shank's markers in the thigh's frame, straight below it at the knee joint (0, 0, -420).
std::vector<Eigen::Vector3d> ShankAtTheKnee(const BodyModel& m) {
  RigidTransform shank;
  shank.translation = Eigen::Vector3d(0, 0, -420);
  std::vector<Eigen::Vector3d> w;
  for (const Eigen::Vector3d& x : m.parts[1].local_mm) w.push_back(shank * x);
  return w;
}

TEST(Labeler, IsolatedSingleTrianglesCanBeLeftUnlabeled) {
  const BodyModel m = ThighAndShank();
  LabelerOptions strict;
  strict.isolated_min_found = 4;
  Labeler lab(m, {}), lab_strict(m, strict);
  const std::vector<double> alone = Flatten(ShankAtTheKnee(m));
  std::vector<double> both = Flatten(m.parts[0].local_mm);
  both.insert(both.end(), alone.begin(), alone.end());
  EXPECT_EQ(lab.Label(both.data(), 7).assignment, (std::vector<int>{0, 1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(lab_strict.Label(both.data(), 7).assignment, (std::vector<int>{0, 1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(lab.Label(alone.data(), 3).assignment, (std::vector<int>{4, 5, 6}));
  EXPECT_EQ(lab_strict.Label(alone.data(), 3).assignment, (std::vector<int>{-1, -1, -1}));
  LabelerOptions bad;
  bad.isolated_min_found = 2;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  // A lone triangle does not seed the temporal prior; a part with a found neighbour does.
  const LabelResult lone = lab.Label(alone.data(), 3);
  ASSERT_TRUE(lone.parts[1].found && lone.parts[1].isolated);
  EXPECT_FALSE(lab.Label(alone.data(), 3, &lone).parts[1].tracked);
  const LabelResult full = lab.Label(both.data(), 7);
  ASSERT_FALSE(full.parts[1].isolated);
  const LabelResult next = lab.Label(both.data(), 7, &full);
  EXPECT_TRUE(next.parts[1].tracked);
  EXPECT_TRUE(lab.Label(alone.data(), 3, &next).parts[1].tracked);  // tracked, then alone: kept
}

TEST(Labeler, LooseLoneTrianglesStayUnlabeled) {
  // The shank alone (no neighbour found, three markers) with one marker pushed 2.5 mm out along
  // the triangle: still inside the search's tolerance, but a loose fit for a lone triangle.
  const BodyModel m = ThighAndShank();
  LabelerOptions off;
  off.isolated_max_rms = 1.0;
  Labeler lab(m, {}), lab_off(m, off);
  const std::vector<Eigen::Vector3d> w = ShankAtTheKnee(m);
  const std::vector<double> exact = Flatten(w), loose = Flatten(PushedOut(w, 2.5));
  const LabelResult found = lab_off.Label(loose.data(), 3);
  ASSERT_TRUE(found.parts[1].found && found.parts[1].isolated);
  ASSERT_GT(found.parts[1].rms_mm, 0.3 * 3.0);  // the case under test: loose, yet found
  EXPECT_EQ(found.assignment, (std::vector<int>{4, 5, 6}));
  EXPECT_EQ(lab.Label(loose.data(), 3).assignment, (std::vector<int>{-1, -1, -1}));
  EXPECT_EQ(lab.Label(exact.data(), 3).assignment, (std::vector<int>{4, 5, 6}));
  // Tracked from a frame where the shank had its thigh, the same loose triangle is corroborated.
  std::vector<double> both = Flatten(m.parts[0].local_mm);
  both.insert(both.end(), exact.begin(), exact.end());
  const LabelResult full = lab.Label(both.data(), 7);
  ASSERT_FALSE(full.parts[1].isolated);
  const LabelResult tracked = lab.Label(loose.data(), 3, &full);
  EXPECT_TRUE(tracked.parts[1].tracked);
  EXPECT_EQ(tracked.assignment, (std::vector<int>{4, 5, 6}));
  LabelerOptions bad;
  bad.isolated_max_rms = 0.0;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  bad = LabelerOptions{};
  bad.isolated_max_rms_mm = -1.0;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  LabelerOptions lone_bidirectional;
  lone_bidirectional.bidirectional = true;  // without use_prior
  EXPECT_THROW(lone_bidirectional.Check(), std::invalid_argument);
}

TEST(Labeler, LoneTrianglesOfLooseClustersMustFitWithinMillimetres) {
  // A thigh cluster with a 20 mm tolerance (skin motion), alone: 4 mm rms is a fifth of its
  // tolerance, but more than a right triangle shows; the absolute cap leaves it unlabeled.
  // Edges 100, 277 and 333 mm: no two within twice the tolerance, so no rival labeling.
  const BodyModel m = ThighAndShank({{0, 0, -60}, {100, 0, -60}, {-120, 250, -60}}, 20.0);
  const std::vector<double> xyz = Flatten(PushedOut(m.parts[1].local_mm, 8.0));
  LabelerOptions wide;
  wide.isolated_max_rms_mm = 10.0;
  Labeler lab(m, {}), lab_wide(m, wide);
  const LabelResult r = lab_wide.Label(xyz.data(), 3);
  ASSERT_TRUE(r.parts[1].found && r.parts[1].isolated);
  ASSERT_GT(r.parts[1].rms_mm, 3.0);  // the case under test
  ASSERT_LT(r.parts[1].rms_mm, 0.3 * 20.0);
  EXPECT_EQ(r.assignment, (std::vector<int>{4, 5, 6}));
  EXPECT_EQ(lab.Label(xyz.data(), 3).assignment, (std::vector<int>{-1, -1, -1}));
}

TEST(Labeler, ALoneTriangleBesideAPartlySeenNeighbourMayFitLooser) {
  // The loose cluster above (tolerance 20 mm, 3-6 mm rms), now with two thigh markers in view
  // (T2, T3: too few for the thigh) where the bands and the knee joint placed by the shank's
  // pose put them: a partly seen neighbour, and the cap is isolated_supported_max_rms_mm (6 mm)
  // instead of 3. Without T2 and T3, with them 30 mm off, or with that cap at 3 mm, the
  // triangle stays unlabeled.
  BodyModel m = ThighAndShank({{0, 0, -60}, {100, 0, -60}, {-120, 250, -60}}, 20.0);
  RigidTransform shank;
  shank.translation = Eigen::Vector3d(0, 0, -420);  // the knee joint at the shank's origin
  for (int t : {2, 3})
    for (int v = 0; v < 3; ++v) {
      const double d = (m.parts[0].local_mm[t] - shank * m.parts[1].local_mm[v]).norm();
      m.links[0].bands.push_back({t, 4 + v, d - 12.0, d + 12.0});
    }
  LabelerOptions strict;
  strict.isolated_supported_max_rms_mm = 3.0;
  Labeler lab(m, {}), lab_strict(m, strict);
  std::mt19937_64 rng(31);
  for (int trial = 0; trial < 10; ++trial) {
    const RigidTransform t = TrialMotion(rng, trial, Eigen::Vector3d(-70.0, 40.0, 20.0));
    std::vector<Eigen::Vector3d> shank_pts;
    for (const Eigen::Vector3d& x : m.parts[1].local_mm) shank_pts.push_back(t * (shank * x));
    shank_pts = PushedOut(shank_pts, 8.0);
    // thigh: T2 and T3 where they are (0), 30 mm off (1), or out of view (2).
    for (int thigh = 0; thigh < 3; ++thigh) {
      std::vector<Eigen::Vector3d> pts = shank_pts;
      std::vector<int> ids = {4, 5, 6};
      const Eigen::Vector3d off = thigh == 1 ? Eigen::Vector3d(0, 30, 0) : Eigen::Vector3d::Zero();
      if (thigh < 2)
        for (int k : {2, 3}) pts.push_back(t * (m.parts[0].local_mm[k] + off)), ids.push_back(k);
      Scene s = MakeScene(pts, rng, 0.0, 2, 0.2);
      for (int& id : s.truth)
        if (id >= 0) id = ids[id];
      const LabelResult a = lab.Label(s.xyz.data(), s.num_points());
      const LabelResult b = lab_strict.Label(s.xyz.data(), s.num_points());
      const std::string what = "trial " + std::to_string(trial) + " thigh " + std::to_string(thigh);
      ASSERT_TRUE(a.parts[1].found && a.parts[1].isolated && !a.parts[0].found) << what;
      ASSERT_GT(a.parts[1].rms_mm, 3.0) << what;  // the case under test: beyond the plain cap
      ASSERT_LT(a.parts[1].rms_mm, std::min(6.0, 0.3 * 20.0)) << what;
      EXPECT_EQ(a.parts[1].partly_seen_neighbour, thigh == 0) << what;
      for (int k = 0; k < s.num_points(); ++k) {
        const int id = s.truth[k];
        EXPECT_EQ(a.assignment[k], thigh == 0 && id >= 4 ? id : -1) << what << " point " << k;
        EXPECT_EQ(b.assignment[k], -1) << what << " point " << k;
      }
    }
  }
  LabelerOptions bad;
  bad.isolated_supported_max_rms_mm = 0.0;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  bad = LabelerOptions{};
  bad.continuity_coast_frames = -1;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace ptm::label

// The widened search for parts whose markers drifted beyond the fit (widen_factor).
#include "ptm/label/labeler.h"

#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "ptm/label/labeler_test_util.h"
#include "ptm/label/scenes.h"

namespace ptm::label {
namespace {

// The thigh of ThighAndIsoscelesShank and an asymmetric 4-marker shank whose markers hold their
// places within 2 mm each (the part's tolerance 10 mm), the two jointed at the knee.
BodyModel ThighAndTightShank() {
  BodyModel m;
  m.marker_names = {"T1", "T2", "T3", "T4", "S1", "S2", "S3", "S4"};
  m.parts.push_back(Thigh());
  m.parts.push_back(
      {"shank", {4, 5, 6, 7}, {{0, 0, -100}, {45, 10, -220}, {-35, -5, -260}, {5, 30, -330}}, 10.0, {2.2, 2.2, 2.2, 2.2}});
  LinkModel link{0, 1, {}, {}};
  link.joints.push_back({Eigen::Vector3d(10, 60, -420), Eigen::Vector3d(0, 60, 0), 10.0});
  m.links.push_back(link);
  return m;
}

TEST(Labeler, AWidenedSearchFindsAPartWhoseMarkersDriftedWhereItsNeighbourVouchesForIt) {
  const BodyModel m = ThighAndTightShank();
  const RigidTransform shank = KneeBentShank();
  // The world in the thigh's frame, the shank's S3 and S4 moved `drift` mm down its axis: at 5.5
  // every triangle of the shank has an edge 5.1-5.5 mm off, beyond its 4.4 mm band (6.6 widened);
  // the pose still puts the knee within 10 mm of the thigh's.
  auto world_of = [&](const RigidTransform& sh, double drift) {
    std::vector<Eigen::Vector3d> w;
    for (int k = 0; k < 4; ++k) w.push_back(m.parts[0].local_mm[k]);
    for (int k = 0; k < 4; ++k)
      w.push_back(sh * (m.parts[1].local_mm[k] + (k >= 2 ? Eigen::Vector3d(0, 0, -drift) : Eigen::Vector3d::Zero())));
    return w;
  };
  LabelerOptions tight;
  tight.widen_factor = 1.0;
  Labeler lab(m, {}), lab_tight(m, tight);
  std::mt19937_64 rng(31);
  for (int trial = 0; trial < 20; ++trial) {
    const RigidTransform t = TrialMotion(rng, trial, Eigen::Vector3d(100.0, -50.0, 20.0));
    auto scene_of = [&](const std::vector<Eigen::Vector3d>& w, int first, int last) {
      std::vector<Eigen::Vector3d> moved;
      for (int k = first; k < last; ++k) moved.push_back(t * w[k]);
      return MakeScene(moved, rng, 0.0, 0, 0.1);
    };
    // Both parts: the tight labeler finds no shank, the widened search finds it, the knee vouching.
    const Scene s = scene_of(world_of(shank, 5.5), 0, 8);
    const LabelResult a = lab_tight.Label(s.xyz.data(), s.num_points());
    const LabelResult b = lab.Label(s.xyz.data(), s.num_points());
    EXPECT_FALSE(a.parts[1].found) << "trial " << trial;
    ASSERT_TRUE(b.parts[1].found) << "trial " << trial;
    EXPECT_TRUE(b.parts[1].widened);
    EXPECT_FALSE(b.parts[0].widened);
    for (int k = 0; k < s.num_points(); ++k) {
      EXPECT_EQ(a.assignment[k], s.truth[k] < 4 ? s.truth[k] : -1) << "trial " << trial;
      EXPECT_EQ(b.assignment[k], s.truth[k]) << "trial " << trial;
    }
    // The shank alone: nothing vouches for it, it stays unlabeled.
    const Scene alone = scene_of(world_of(shank, 5.5), 4, 8);
    const LabelResult c = lab.Label(alone.xyz.data(), alone.num_points());
    for (int k = 0; k < alone.num_points(); ++k) EXPECT_EQ(c.assignment[k], -1) << "trial " << trial;
    // The drifted shank 25 mm off the knee: the joint does not hold, the thigh vouches for nothing.
    RigidTransform off = shank;
    off.translation += Eigen::Vector3d(0, 25, 0);
    const Scene apart = scene_of(world_of(off, 5.5), 0, 8);
    const LabelResult d = lab.Label(apart.xyz.data(), apart.num_points());
    EXPECT_FALSE(d.parts[1].found) << "trial " << trial;
    for (int k = 0; k < apart.num_points(); ++k) EXPECT_EQ(d.assignment[k], apart.truth[k] < 4 ? apart.truth[k] : -1);
  }
}

}  // namespace
}  // namespace ptm::label

// The labeler on whole frames: complete, with dropout and ghosts, under rigid motion, NaN rows.
#include "ptm/label/labeler.h"

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "ptm/label/labeler_test_util.h"
#include "ptm/label/scenes.h"

namespace ptm::label {
namespace {

TEST(Labeler, CleanFullBodyIsLabeledCompletely) {
  const ArticulatedBody body = ArticulatedBody::FullBody48(1);
  Labeler lab(body.model(), {});
  std::mt19937_64 rng(5);
  for (int f = 0; f < 50; ++f) {
    const Scene s = body.Sample(rng, 0.0, 0, 0.3);
    const LabelResult r = lab.Label(s.xyz.data(), s.num_points());
    for (int k = 0; k < s.num_points(); ++k) ASSERT_EQ(r.assignment[k], s.truth[k]) << "frame " << f;
    EXPECT_TRUE(r.estimated_markers.empty());
    for (const PartResult& p : r.parts) {
      EXPECT_TRUE(p.found);
      EXPECT_LT(p.rms_mm, 1.5);
      EXPECT_GE(p.num_candidates, 1);
    }
    EXPECT_TRUE(r.search_complete);
    EXPECT_GT(r.time_us, 0.0);
  }
}

TEST(Labeler, DropoutAndGhostsRarelyMislabel) {
  const ArticulatedBody body = ArticulatedBody::FullBody48(2);
  Labeler lab(body.model(), {});
  std::mt19937_64 rng(6);
  Score score;
  int estimated = 0;
  double est_err2 = 0;
  for (int f = 0; f < 300; ++f) {
    std::mt19937_64 pose_rng(1000 + f);
    const std::vector<Eigen::Vector3d> world = body.Pose(pose_rng, 35.0);
    const Scene s = MakeScene(world, rng, 0.1, 2, 0.5);
    const LabelResult r = lab.Label(s.xyz.data(), s.num_points());
    Accumulate(body.model(), s, r, &score);
    for (size_t e = 0; e < r.estimated_markers.size(); ++e) {
      est_err2 += (r.estimated_positions[e] - world[r.estimated_markers[e]]).squaredNorm();
      ++estimated;
    }
  }
  EXPECT_GT(score.findable_correct, 0.995 * score.findable);
  EXPECT_GT(score.correct, 0.8 * score.visible);  // 3-marker parts that lost one cannot be found
  EXPECT_LT(score.wrong, 0.002 * score.visible);
  EXPECT_LT(score.ghosts_labeled, 6);
  ASSERT_GT(estimated, 100);
  EXPECT_LT(std::sqrt(est_err2 / estimated), 5.0);
}

TEST(Labeler, InvariantUnderRigidMotionOfScene) {
  const ArticulatedBody body = ArticulatedBody::FullBody48(3);
  Labeler lab(body.model(), {});
  std::mt19937_64 rng(7);
  for (int f = 0; f < 40; ++f) {
    Scene s = body.Sample(rng, 0.1, 2, 0.5);
    const LabelResult a = lab.Label(s.xyz.data(), s.num_points());
    RigidTransform t;
    t.rotation = RandomRotation(rng);
    t.translation = Eigen::Vector3d(5000, -3000, 1234);
    RigidMove(&s.xyz, t);
    const LabelResult b = lab.Label(s.xyz.data(), s.num_points());
    ASSERT_EQ(a.assignment, b.assignment) << "frame " << f;
    ASSERT_EQ(a.estimated_markers, b.estimated_markers);
    for (size_t e = 0; e < a.estimated_positions.size(); ++e)
      EXPECT_LT((t * a.estimated_positions[e] - b.estimated_positions[e]).norm(), 1e-3);
  }
}

TEST(Labeler, NanRowsIgnored) {
  const ArticulatedBody body = ArticulatedBody::FullBody48(5);
  Labeler lab(body.model(), {});
  std::mt19937_64 rng(9);
  Scene s = body.Sample(rng, 0.0, 0, 0.3);
  std::vector<double> xyz = {std::nan(""), 0, 0};
  xyz.insert(xyz.end(), s.xyz.begin(), s.xyz.end());
  const LabelResult r = lab.Label(xyz.data(), s.num_points() + 1);
  ASSERT_EQ(static_cast<int>(r.assignment.size()), s.num_points() + 1);
  EXPECT_EQ(r.assignment[0], -1);
  for (int k = 0; k < s.num_points(); ++k) EXPECT_EQ(r.assignment[k + 1], s.truth[k]);
}

TEST(Labeler, AmbiguousPartEstimatesNothing) {
  // Observed: an isosceles triangle of a 4-marker part (the fourth marker, which would tell the
  // two orientations apart, is missing). The apex is labeled; the symmetric pair is not, and the
  // missing marker is not estimated (its position depends on the orientation).
  BodyModel m;
  m.marker_names = {"A", "B", "C", "D"};
  m.parts.push_back({"p", {0, 1, 2, 3}, {{0, 0, 0}, {60, 0, 100}, {-60, 0, 100}, {30, 50, 40}}, 2.0, {}});
  Labeler lab(m, {});
  const std::vector<double> xyz = {0, 0, 0, 60, 0, 100, -60, 0, 100};
  const LabelResult r = lab.Label(xyz.data(), 3);
  EXPECT_EQ(r.assignment, (std::vector<int>{0, -1, -1}));
  EXPECT_TRUE(r.estimated_markers.empty());
  EXPECT_EQ(r.parts[0].num_ambiguous, 2);
}

}  // namespace
}  // namespace ptm::label

// CompileBody: the search's view of the labeling element model.
#include "ptm/label/compile_body.h"

#include <cmath>

#include <gtest/gtest.h>

#include "ptm/label/labeler_test_util.h"
#include "ptm/label/scene.h"

namespace ptm::label {
namespace {

// A band's reject range is the band plus its slack, widened by a pinning joint to every distance
// the joint allows in any posture; a joint looser than kPinningJointMm widens nothing.
TEST(CompileBody, APinningJointWidensTheRejectRangeOfItsBands) {
  for (const double joint_tol : {10.0, 40.0}) {
    BodyModel m = ThighAndIsoscelesShankWithBands(KneeBentShank());
    const LinkJoint joint{Eigen::Vector3d(10, 60, -420), Eigen::Vector3d(0, 60, 0), joint_tol};
    m.links[0].joints.push_back(joint);
    const CompiledBody body = CompileBody(m, 0);
    ASSERT_EQ(body.links[0].size(), m.links[0].bands.size());
    for (size_t i = 0; i < body.links[0].size(); ++i) {
      const CompiledBody::LinkRef& l = body.links[0][i];
      const LinkBand& b = m.links[0].bands[i];
      EXPECT_FLOAT_EQ(l.min_mm, b.min_mm);
      EXPECT_FLOAT_EQ(l.max_mm, b.max_mm);
      const double slack = kBandSlackMm + 0.25 * (b.max_mm - b.min_mm);
      double lo = b.min_mm - slack, hi = b.max_mm + slack;
      if (joint_tol <= kPinningJointMm) {
        const double ra = (m.parts[0].local_mm[l.local] - joint.local_a).norm();
        const double rb = (m.parts[1].local_mm[l.other_local] - joint.local_b).norm();
        const double loose = joint_tol + 2 * 3.0;  // both parts' tolerance is 3 mm
        lo = std::min(lo, std::abs(ra - rb) - loose);
        hi = std::max(hi, ra + rb + loose);
        EXPECT_GT(hi - lo, 2 * (b.max_mm - b.min_mm));
      }
      EXPECT_NEAR(l.reject_min_mm, lo, 1e-3);
      EXPECT_NEAR(l.reject_max_mm, hi, 1e-3);
      // The other direction holds the same ranges.
      EXPECT_FLOAT_EQ(body.links[1][i].reject_min_mm, l.reject_min_mm);
      EXPECT_FLOAT_EQ(body.links[1][i].reject_max_mm, l.reject_max_mm);
    }
  }
}

// Two subjects of one linked model are exchanged by exactly one marker permutation; a subject
// with a different model (here its knee bent another way) is no twin.
TEST(CompileBody, TwoSubjectsOfOneModelAreExchangedByOneMarkerPermutation) {
  const BodyModel one = ThighAndIsoscelesShankWithBands(KneeBentShank());
  const SceneModel twins = MakeSceneModel({{"alice", one}, {"bob", one}});
  const CompiledBody body = CompileBody(twins.body, 0);
  ASSERT_EQ(body.subject_swaps.size(), 1u);
  const std::vector<int>& swap = body.subject_swaps[0];
  const int n = one.num_markers();
  for (int m = 0; m < 2 * n; ++m) EXPECT_EQ(swap[m], m < n ? m + n : m - n) << m;
  BodyModel other = one;
  other.parts[1].local_mm[0] += Eigen::Vector3d(0, 0, 5);
  EXPECT_TRUE(CompileBody(MakeSceneModel({{"alice", one}, {"carol", other}}).body, 0).subject_swaps.empty());
  EXPECT_TRUE(CompileBody(one, 0).subject_swaps.empty());
}

}  // namespace
}  // namespace ptm::label

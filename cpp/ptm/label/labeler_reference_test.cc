// The paper's method as written (Method::kReference) against the fast one, and congruent parts.
#include "ptm/label/labeler.h"

#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "ptm/label/labeler_test_util.h"
#include "ptm/label/scenes.h"

namespace ptm::label {
namespace {

TEST(Labeler, ReferenceAgreesWithFastOnUnambiguousScenes) {
  const ArticulatedBody body = ArticulatedBody::Table3(6);
  LabelerOptions ref;
  ref.method = Method::kReference;
  Labeler fast(body.model(), {}), slow(body.model(), ref);
  std::mt19937_64 rng(10);
  int compared = 0;
  for (int f = 0; f < 60; ++f) {
    const Scene s = body.Sample(rng, f % 2 ? 0.1 : 0.0, 2, 0.5);
    const LabelResult a = fast.Label(s.xyz.data(), s.num_points());
    const LabelResult b = slow.Label(s.xyz.data(), s.num_points());
    ASSERT_TRUE(b.search_complete);
    // Unambiguous: every part has at most one confirmed candidate in both methods.
    bool unambiguous = true;
    for (size_t p = 0; p < a.parts.size(); ++p) {
      ASSERT_EQ(a.parts[p].num_candidates, b.parts[p].num_candidates);
      unambiguous = unambiguous && a.parts[p].num_candidates <= 1;
    }
    if (!unambiguous) continue;
    ++compared;
    ASSERT_EQ(a.assignment, b.assignment) << "frame " << f;
  }
  EXPECT_GT(compared, 40);
}

TEST(Labeler, ReferenceAgreesOnTable1Scenes) {
  // Six congruent parts: the instances are interchangeable, but which points are labeled (and
  // the per-part candidate counts) must agree.
  for (int m : {4, 5}) {
    const Table1Case tc = MakeTable1Case(m, 36, 100 + m);
    LabelerOptions ref;
    ref.method = Method::kReference;
    Labeler fast(tc.model, {}), slow(tc.model, ref);
    const LabelResult a = fast.Label(tc.scene.xyz.data(), tc.scene.num_points());
    const LabelResult b = slow.Label(tc.scene.xyz.data(), tc.scene.num_points());
    for (int k = 0; k < tc.scene.num_points(); ++k) {
      EXPECT_EQ(a.assignment[k] >= 0, tc.scene.truth[k] >= 0);
      EXPECT_EQ(b.assignment[k] >= 0, tc.scene.truth[k] >= 0);
      if (a.assignment[k] >= 0) {
        EXPECT_EQ(a.assignment[k] % m, tc.scene.truth[k] % m);  // same vertex
      }
    }
    for (int p = 0; p < 6; ++p) {
      EXPECT_EQ(a.parts[p].num_candidates, 6);
      EXPECT_EQ(b.parts[p].num_candidates, 6);
    }
  }
}

TEST(Labeler, CongruentPartsAreBoundedByTheCandidatesLeft) {
  // Six interchangeable parts take candidates in increasing key order, one per key: once one
  // takes candidate c, at most the candidates of larger keys are left for the parts after it.
  // Bounding by that, the whole-body search of a Table 1 scene visits under 100 nodes (about
  // 165 when every later part was assumed to take its best candidate), and finds what the
  // exhaustive reference finds.
  LabelerOptions ref;
  ref.method = Method::kReference;
  for (const auto& [m, n] : std::vector<std::pair<int, int>>{{4, 24}, {4, 42}, {5, 30}, {6, 36}, {7, 42}})
    for (uint64_t seed = 0; seed < 3; ++seed) {
      const Table1Case tc = MakeTable1Case(m, n, 900 + seed);
      const LabelResult a = Labeler(tc.model, {}).Label(tc.scene.xyz.data(), tc.scene.num_points());
      const LabelResult b = Labeler(tc.model, ref).Label(tc.scene.xyz.data(), tc.scene.num_points());
      EXPECT_LT(a.nodes, 100) << m << "x6/" << n << " seed " << seed;
      for (int k = 0; k < tc.scene.num_points(); ++k) {
        ASSERT_EQ(a.assignment[k] >= 0, b.assignment[k] >= 0) << m << "x6/" << n << " seed " << seed;
        if (a.assignment[k] >= 0) {
          EXPECT_EQ(a.assignment[k] % m, b.assignment[k] % m);
        }
      }
    }
}

TEST(Labeler, SharedSearchesOfIdenticalPartsChangeNothing) {
  for (int m : {4, 6}) {
    const Table1Case tc = MakeTable1Case(m, 42, 300 + m);
    LabelerOptions unshared;
    unshared.share_searches = false;
    Labeler a(tc.model, {}), b(tc.model, unshared);
    const LabelResult ra = a.Label(tc.scene.xyz.data(), tc.scene.num_points());
    const LabelResult rb = b.Label(tc.scene.xyz.data(), tc.scene.num_points());
    EXPECT_EQ(ra.assignment, rb.assignment);
    for (size_t p = 0; p < ra.parts.size(); ++p) {
      EXPECT_EQ(ra.parts[p].num_candidates, rb.parts[p].num_candidates);
      EXPECT_EQ(ra.parts[p].triangle_hits, rb.parts[p].triangle_hits);
    }
  }
}

}  // namespace
}  // namespace ptm::label

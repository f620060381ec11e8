#include "ptm/label/part_search.h"

#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "ptm/label/scenes.h"

namespace ptm::label {
namespace {

CompiledPart Compile(const PartModel& part) {
  CompiledPart cp;
  cp.num_markers = static_cast<int>(part.markers.size());
  cp.tolerance = static_cast<float>(part.tolerance_mm);
  cp.local = part.local_mm;
  cp.vertex_tolerance.assign(cp.num_markers, static_cast<float>(part.tolerance_mm));
  cp.triangles = RankTriangles(part, 0);
  return cp;
}

PartModel RandomPart(int m, std::mt19937_64& rng) {
  PartModel part;
  part.name = "p";
  part.local_mm = RandomPolyhedron(m, 200.0, 4.0, rng);
  for (int k = 0; k < m; ++k) part.markers.push_back(k);
  part.tolerance_mm = 3.0;
  return part;
}

TEST(RankTriangles, LeastIsoscelesFirst) {
  PartModel part;
  part.name = "p";
  part.markers = {0, 1, 2, 3};
  // A-B-C is isosceles (AB = AC); A-B-D has three clearly different edges.
  part.local_mm = {{0, 0, 0}, {100, 0, 0}, {0, 100, 0}, {40, -60, 70}};
  part.tolerance_mm = 3.0;
  const auto tris = RankTriangles(part, 0);
  ASSERT_EQ(tris.size(), 4u);
  const auto& t = tris.front();
  const bool has_c = t.a == 2 || t.b == 2 || t.c == 2;
  EXPECT_FALSE(has_c && (t.a == 0 || t.b == 0 || t.c == 0) && (t.a == 1 || t.b == 1 || t.c == 1));
  EXPECT_GE(t.d_ab, t.d_ac);
  EXPECT_GE(t.d_ab, t.d_bc);
}

struct Placed {
  std::vector<double> xyz;
  std::vector<int> truth;
};

Placed Place(const PartModel& part, const RigidTransform& pose, int num_random, std::mt19937_64& rng,
             int drop = -1) {
  std::vector<Eigen::Vector3d> world;
  for (const auto& x : part.local_mm) world.push_back(pose * x);
  Placed out;
  std::uniform_real_distribution<double> u(-1000, 1000);
  std::vector<std::pair<Eigen::Vector3d, int>> pts;
  for (int k = 0; k < static_cast<int>(world.size()); ++k)
    if (k != drop) pts.emplace_back(world[k], k);
  for (int r = 0; r < num_random; ++r) pts.emplace_back(Eigen::Vector3d(u(rng), u(rng), u(rng)), -1);
  std::shuffle(pts.begin(), pts.end(), rng);
  for (const auto& [x, id] : pts) {
    out.xyz.insert(out.xyz.end(), {x(0), x(1), x(2)});
    out.truth.push_back(id);
  }
  return out;
}

TEST(SearchPart, FindsPosedPolyhedronAmongRandomPoints) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 30; ++trial) {
    const PartModel part = RandomPart(4 + trial % 4, rng);
    const CompiledPart cp = Compile(part);
    RigidTransform pose;
    pose.rotation = RandomRotation(rng);
    pose.translation = Eigen::Vector3d(100, -300, 500);
    const Placed s = Place(part, pose, 30, rng);
    const int n = static_cast<int>(s.truth.size());
    DistanceTable table;
    table.Build(s.xyz.data(), n);
    PartWorkspace ws;
    CandidateSet fast, ref;
    SearchPart(cp, s.xyz.data(), n, table, {}, &ws, &fast);
    SearchPartReference(cp, s.xyz.data(), n, table, {}, &ws, &ref);
    ASSERT_GE(fast.size(), 1);
    const int* map = fast.mapping(0);
    EXPECT_EQ(fast[0].num_found, cp.num_markers);
    for (int v = 0; v < cp.num_markers; ++v) EXPECT_EQ(s.truth[map[v]], v);
    EXPECT_LT((fast[0].world_from_part.rotation - pose.rotation).norm(), 1e-6);
    // The paper's linear-scan search finds exactly the same candidates.
    ASSERT_EQ(ref.size(), fast.size());
    for (int c = 0; c < fast.size(); ++c)
      for (int v = 0; v < cp.num_markers; ++v) EXPECT_EQ(ref.mapping(c)[v], fast.mapping(c)[v]);
    EXPECT_EQ(ref.triangle_hits, fast.triangle_hits);
  }
}

TEST(SearchPart, MissingTriangleVertexRecoveredAndEstimated) {
  std::mt19937_64 rng(12);
  const PartModel part = RandomPart(5, rng);
  const CompiledPart cp = Compile(part);
  RigidTransform pose;
  pose.rotation = RandomRotation(rng);
  pose.translation = Eigen::Vector3d(-50, 20, 900);
  const int drop = cp.triangles.front().a;  // the best triangle loses a vertex
  const Placed s = Place(part, pose, 25, rng, drop);
  const int n = static_cast<int>(s.truth.size());
  DistanceTable table;
  table.Build(s.xyz.data(), n);
  PartWorkspace ws;
  CandidateSet set;
  SearchPart(cp, s.xyz.data(), n, table, {}, &ws, &set);
  ASSERT_GE(set.size(), 1);
  EXPECT_GT(set.triangles_searched, 1);
  EXPECT_EQ(set[0].num_found, 4);
  EXPECT_EQ(set.mapping(0)[drop], -1);
  EXPECT_LT((set.position(0)[drop] - pose * part.local_mm[drop]).norm(), 1e-6);
  for (int v = 0; v < cp.num_markers; ++v)
    if (v != drop) {
      EXPECT_EQ(s.truth[set.mapping(0)[v]], v);
    }
}

TEST(SearchPart, MirrorImageIsNotAccepted) {
  std::mt19937_64 rng(13);
  const PartModel part = RandomPart(5, rng);
  PartModel mirror = part;
  for (auto& x : mirror.local_mm) x(2) = -x(2);
  const CompiledPart cp = Compile(part);
  RigidTransform pose;
  const Placed s = Place(mirror, pose, 0, rng);
  DistanceTable table;
  table.Build(s.xyz.data(), 5);
  PartWorkspace ws;
  CandidateSet set;
  SearchPart(cp, s.xyz.data(), 5, table, {}, &ws, &set);
  for (int c = 0; c < set.size(); ++c) EXPECT_LT(set[c].num_found, 5);
  EXPECT_GT(set.triangle_hits, 0);  // triangles match (they are congruent), confirmation refuses
}

TEST(TrackPart, ConfirmsFromPrior) {
  std::mt19937_64 rng(14);
  const PartModel part = RandomPart(4, rng);
  const CompiledPart cp = Compile(part);
  RigidTransform pose;
  pose.rotation = RandomRotation(rng);
  const Placed s = Place(part, pose, 10, rng);
  PartWorkspace ws;
  CandidateSet set;
  set.Reset(cp.num_markers);
  RigidTransform prior = pose;
  prior.translation += Eigen::Vector3d(1.0, -1.0, 0.5);
  ASSERT_TRUE(TrackPart(cp, prior, 6.0, s.xyz.data(), static_cast<int>(s.truth.size()), {}, &ws, &set));
  EXPECT_EQ(set[0].num_found, 4);
  RigidTransform wrong = pose;
  wrong.translation += Eigen::Vector3d(300, 0, 0);
  set.Reset(cp.num_markers);
  EXPECT_FALSE(TrackPart(cp, wrong, 6.0, s.xyz.data(), static_cast<int>(s.truth.size()), {}, &ws, &set));
}

}  // namespace
}  // namespace ptm::label

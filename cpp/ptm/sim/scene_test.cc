#include "ptm/sim/scene.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace ptm::sim {
namespace {

TEST(RandomPolyhedron, IsAsymmetricAndCentred) {
  Xorshift64Star rng(4);
  for (int n = 3; n <= 7; ++n) {
    auto p = RandomPolyhedron(rng, n, 250.0, 40.0, 5.0);
    ASSERT_TRUE(p.has_value()) << n;
    std::vector<double> d;
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) d.push_back((p->row(i) - p->row(j)).norm());
    std::sort(d.begin(), d.end());
    EXPECT_GE(d.front(), 40.0);
    for (size_t i = 1; i < d.size(); ++i) EXPECT_GE(d[i] - d[i - 1], 5.0);
    EXPECT_LT(p->colwise().mean().norm(), 1e-9);
  }
  // Impossible: 6 markers 300 mm apart in a 100 mm cube.
  EXPECT_FALSE(RandomPolyhedron(rng, 6, 100.0, 300.0, 0.0, 50).has_value());
}

TEST(PolyhedraScene, BodiesAreRigidAndStayInTheVolume) {
  PolyhedraSceneOptions o;
  o.num_bodies = 6;
  o.num_distractors = 3;
  o.volume_min_mm = Eigen::Vector3d(-1000, -800, 300);
  o.volume_max_mm = Eigen::Vector3d(1000, 800, 1700);
  o.seed = 9;
  const PolyhedraScene s(o);
  ASSERT_EQ(s.num_bodies(), 6);
  EXPECT_EQ(s.labels().back(), "D2");
  EXPECT_EQ(s.body_of_marker().back(), -1);
  PointsX3 p0, p;
  s.Positions(0.0, &p0);
  ASSERT_EQ(p0.rows(), s.num_markers());
  for (int k = 1; k <= 400; ++k) {
    const double t = 0.05 * k;
    s.Positions(t, &p);
    for (int i = 0; i < s.num_markers(); ++i)
      for (int j = 0; j < s.num_markers(); ++j) {
        if (s.body_of_marker()[i] < 0 || s.body_of_marker()[i] != s.body_of_marker()[j]) continue;
        ASSERT_NEAR((p.row(i) - p.row(j)).norm(), (p0.row(i) - p0.row(j)).norm(), 1e-9);
      }
    for (int b = 0; b < s.num_bodies(); ++b) {
      const Eigen::Vector3d c = s.WorldFromBody(b, t).t;
      ASSERT_TRUE((c.array() >= o.volume_min_mm.array()).all() &&
                  (c.array() <= o.volume_max_mm.array()).all())
          << "body " << b << " at t " << t << ": " << c.transpose();
    }
  }
}

TEST(PolyhedraScene, MotionIsSmoothAndMoves) {
  PolyhedraSceneOptions o;
  o.seed = 3;
  const PolyhedraScene s(o);
  PointsX3 a, b, c;
  double vmax = 0.0, amax = 0.0, travel = 0.0;
  const double dt = 1e-3;
  s.Positions(0.0, &a);
  const PointsX3 start = a;
  s.Positions(dt, &b);
  for (int k = 2; k < 10000; ++k) {
    s.Positions(k * dt, &c);
    vmax = std::max(vmax, ((c - b) / dt).rowwise().norm().maxCoeff());
    amax = std::max(amax, ((c - 2 * b + a) / (dt * dt)).rowwise().norm().maxCoeff());
    travel = std::max(travel, (c - start).rowwise().norm().maxCoeff());
    a = b;
    b = c;
  }
  EXPECT_LT(vmax, 5000.0);   // mm/s
  EXPECT_LT(amax, 50000.0);  // mm/s^2: no jumps
  EXPECT_GT(travel, 500.0);  // it does move
}

TEST(PolyhedraScene, SeededAndGivenShapes) {
  PolyhedraSceneOptions o;
  o.seed = 5;
  PointsX3 a, b, c;
  PolyhedraScene(o).Positions(1.5, &a);
  PolyhedraScene(o).Positions(1.5, &b);
  EXPECT_TRUE(a == b);
  o.seed = 6;
  PolyhedraScene(o).Positions(1.5, &c);
  EXPECT_FALSE(a == c);
  PointsX3 tri(3, 3);
  tri << 0, 0, 0, 100, 0, 0, 0, 170, 0;
  const PolyhedraScene given(o, {tri, tri});
  EXPECT_EQ(given.num_bodies(), 2);
  EXPECT_EQ(given.num_markers(), 6 + o.num_distractors);
  EXPECT_EQ(given.labels()[4], "B1_M1");
}

TEST(PolyhedraSceneOptions, CheckNamesTheField) {
  PolyhedraSceneOptions o;
  o.min_markers_per_body = 2;
  std::string why;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("markers per body"), std::string::npos);
  EXPECT_THROW(PolyhedraScene{o}, std::invalid_argument);
}

}  // namespace
}  // namespace ptm::sim

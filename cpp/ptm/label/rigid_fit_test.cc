#include "ptm/label/rigid_fit.h"

#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "ptm/label/scenes.h"

namespace ptm::label {
namespace {

TEST(FitRigid, RecoversTransform) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-200, 200);
  for (int trial = 0; trial < 50; ++trial) {
    const int n = 3 + trial % 5;
    std::vector<Eigen::Vector3d> part(n), world(n);
    RigidTransform truth;
    truth.rotation = RandomRotation(rng);
    truth.translation = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 10;
    for (int k = 0; k < n; ++k) {
      part[k] = Eigen::Vector3d(u(rng), u(rng), u(rng));
      world[k] = truth * part[k];
    }
    RigidTransform fit;
    const double rms = FitRigid(part.data(), world.data(), n, &fit);
    EXPECT_LT(rms, 1e-8);
    EXPECT_LT((fit.rotation - truth.rotation).norm(), 1e-9);
    EXPECT_NEAR(fit.rotation.determinant(), 1.0, 1e-12);
    EXPECT_LT((fit.translation - truth.translation).norm(), 1e-7);
  }
}

TEST(FitRigid, NeverReturnsReflection) {
  // Mirror-image data: the best proper rotation, never det = -1.
  std::vector<Eigen::Vector3d> part = {{0, 0, 0}, {100, 0, 0}, {0, 80, 0}, {10, 20, 60}};
  std::vector<Eigen::Vector3d> world = part;
  for (auto& w : world) w(2) = -w(2);
  RigidTransform fit;
  const double rms = FitRigid(part.data(), world.data(), 4, &fit);
  EXPECT_NEAR(fit.rotation.determinant(), 1.0, 1e-12);
  EXPECT_GT(rms, 1.0);
}

TEST(TriangleCoefficients, Eq1RoundTripUnderRigidMotion) {
  std::mt19937_64 rng(2);
  const Eigen::Vector3d a(0, 0, 0), b(120, 10, 0), c(20, 90, 5), x(50, 40, 70);
  const Eigen::Vector3d stu = TriangleCoefficients(a, b, c, x);
  EXPECT_LT((FromTriangle(a, b, c, stu) - x).norm(), 1e-9);
  RigidTransform t;
  t.rotation = RandomRotation(rng);
  t.translation = Eigen::Vector3d(300, -200, 1000);
  EXPECT_LT((FromTriangle(t * a, t * b, t * c, stu) - t * x).norm(), 1e-9);
}

}  // namespace
}  // namespace ptm::label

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

TEST(FitRigid, QuaternionSolverAgreesWithTheEigenSolver) {
  // Noisy, planar (three points), thin and large-offset point sets: the QCP solver and the
  // closed-form eigen solver minimise the same function and must agree on the minimiser.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-150, 150);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (int trial = 0; trial < 2000; ++trial) {
    const int n = 3 + trial % 6;
    const double flat = trial % 7 == 0 ? 0.05 : 1.0;  // thin sets
    const double sigma = trial % 3 == 0 ? 0.0 : (trial % 3 == 1 ? 0.5 : 8.0);
    std::vector<Eigen::Vector3d> part(n), world(n);
    RigidTransform truth;
    truth.rotation = RandomRotation(rng);
    truth.translation = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 20;
    for (int k = 0; k < n; ++k) {
      part[k] = Eigen::Vector3d(u(rng), u(rng) * flat, u(rng));
      world[k] = truth * part[k] + sigma * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    }
    RigidTransform qcp, eig;
    const double r1 = FitRigid(part.data(), world.data(), n, &qcp);
    const double r2 = FitRigidEigen(part.data(), world.data(), n, &eig);
    // The eigen solver squares the condition (H^T H): on exact data it can be ~1e-9 mm off.
    ASSERT_LE(r1, r2 + 1e-9 * (1.0 + r2)) << "trial " << trial;
    ASSERT_NEAR(r1, r2, 1e-6 + 1e-9 * r2) << "trial " << trial;
    if (sigma == 0.0) {
      // Exact data: the truth is the minimiser.
      ASSERT_LT((qcp.rotation - truth.rotation).norm(), 1e-9) << "trial " << trial;
      ASSERT_LT((eig.rotation - truth.rotation).norm(), 1e-6) << "trial " << trial;
    }
    ASSERT_LT((qcp.rotation - eig.rotation).norm(), 1e-6) << "trial " << trial;
    ASSERT_LT((qcp.translation - eig.translation).norm(), 1e-4) << "trial " << trial;
    ASSERT_NEAR(qcp.rotation.determinant(), 1.0, 1e-12);
    ASSERT_LT((qcp.rotation.transpose() * qcp.rotation - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  }
}

TEST(FitRigid, CollinearPointsStillGiveAProperRotation) {
  // The rotation about the line is undetermined: any proper rotation that maps the line is a
  // minimiser, and the residual must be the exact one.
  std::mt19937_64 rng(4);
  std::vector<Eigen::Vector3d> part = {{0, 0, 0}, {50, 0, 0}, {120, 0, 0}, {200, 0, 0}};
  RigidTransform truth;
  truth.rotation = RandomRotation(rng);
  truth.translation = Eigen::Vector3d(10, 20, 30);
  std::vector<Eigen::Vector3d> world;
  for (const auto& p : part) world.push_back(truth * p);
  RigidTransform fit;
  const double rms = FitRigid(part.data(), world.data(), 4, &fit);
  EXPECT_LT(rms, 1e-9);
  EXPECT_NEAR(fit.rotation.determinant(), 1.0, 1e-12);
  for (size_t k = 0; k < part.size(); ++k) EXPECT_LT((fit * part[k] - world[k]).norm(), 1e-8);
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

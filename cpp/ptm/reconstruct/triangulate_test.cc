#include "ptm/reconstruct/triangulate.h"

#include <algorithm>
#include <array>
#include <random>

#include <gtest/gtest.h>

#include "ptm/reconstruct/reconstruct_testing.h"

namespace ptm {
namespace {

TEST(ProjectWithJacobian, MatchesGeometryCoreAndNumericJacobian) {
  std::vector<Eigen::Vector2d> angles;
  auto rig = testing::MakeRig(4, &angles);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-600, 600);
  for (size_t c = 0; c < rig.size(); ++c) {
    rig[c].SetAngles(angles[c].x(), angles[c].y());
    const auto intr = rig[c].intrinsics().ToParams();
    for (int k = 0; k < 20; ++k) {
      const Eigen::Vector3d X(u(rng), u(rng), 1000 + u(rng));
      Eigen::Vector2d px, ref;
      Eigen::Matrix<double, 2, 3> J;
      double depth;
      ASSERT_TRUE(ProjectWithJacobian(rig[c].cam_from_world(), intr.data(), X, &px, &J, &depth));
      ASSERT_TRUE(Project(rig[c].intrinsics(), rig[c].cam_from_world() * X, &ref));
      EXPECT_LT((px - ref).norm(), 1e-9);
      for (int a = 0; a < 3; ++a) {
        const double h = 1e-3;
        Eigen::Vector3d Xp = X, Xm = X;
        Xp[a] += h;
        Xm[a] -= h;
        Eigen::Vector2d pp, pm;
        ProjectWithJacobian(rig[c].cam_from_world(), intr.data(), Xp, &pp, nullptr, nullptr);
        ProjectWithJacobian(rig[c].cam_from_world(), intr.data(), Xm, &pm, nullptr, nullptr);
        const Eigen::Vector2d num = (pp - pm) / (2 * h);
        EXPECT_LT((num - J.col(a)).norm(), 1e-6 * (1 + J.col(a).norm())) << "axis " << a;
      }
    }
  }
}

TEST(TriangulateRays, ExactForConsistentRaysAndFailsForParallel) {
  const Eigen::Vector3d X(10, -20, 1500);
  Eigen::Vector3d c[3] = {{0, 0, 3000}, {2000, 0, 3000}, {0, 2500, 2800}};
  Eigen::Vector3d d[3];
  for (int i = 0; i < 3; ++i) d[i] = (X - c[i]).normalized();
  Eigen::Vector3d P;
  ASSERT_TRUE(TriangulateRays(3, c, d, nullptr, &P));
  EXPECT_LT((P - X).norm(), 1e-9);
  Eigen::Vector3d dp[2] = {d[0], d[0]};
  Eigen::Vector3d cp[2] = {c[0], c[0] + Eigen::Vector3d(1, 0, 0)};
  EXPECT_FALSE(TriangulateRays(2, cp, dp, nullptr, &P));
}

TEST(RefinePoint, ConvergesToTheTruthAndReducesResidual) {
  std::vector<Eigen::Vector2d> angles;
  auto rig = testing::MakeRig(5, &angles);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.2);
  std::vector<std::array<double, 7>> intr(rig.size());
  std::vector<Rigidd> poses(rig.size());
  double err_lin = 0, err_gn = 0;
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d X(noise(rng) * 2000, noise(rng) * 2000, 1000 + noise(rng) * 2000);
    TriangulationView views[5];
    Eigen::Vector3d c[5], d[5];
    for (size_t i = 0; i < rig.size(); ++i) {
      rig[i].SetAngles(angles[i].x(), angles[i].y());
      poses[i] = rig[i].cam_from_world();
      intr[i] = rig[i].intrinsics().ToParams();
      Eigen::Vector2d px;
      ASSERT_TRUE(Project(rig[i].intrinsics(), poses[i] * X, &px));
      px += Eigen::Vector2d(noise(rng), noise(rng));
      views[i] = {&poses[i], intr[i].data(), px, 1.0};
      Eigen::Vector3d ray;
      ASSERT_TRUE(Unproject(rig[i].intrinsics(), px, &ray));
      c[i] = rig[i].Center();
      d[i] = poses[i].R.transpose() * ray;
    }
    Eigen::Vector3d P;
    ASSERT_TRUE(TriangulateRays(5, c, d, nullptr, &P));
    err_lin += (P - X).squaredNorm();
    double res[5];
    const RefineResult r = RefinePoint(5, views, &P, res);
    ASSERT_TRUE(r.ok);
    err_gn += (P - X).squaredNorm();
    EXPECT_LT(r.rms_residual_px, 1.0);
    EXPECT_GT(r.rms_residual_mm, 0.0);
  }
  // Reprojection-error refinement is the ML estimate for pixel noise: never worse on average.
  EXPECT_LE(err_gn, err_lin * 1.01);
  EXPECT_LT(std::sqrt(err_gn / 200), 2.0);  // ~0.2 px at ~4 m with alpha 600 -> ~1 mm
}

// Plain Gauss-Newton to convergence (30 iterations, pivoting LDLT), independent of RefinePoint.
Eigen::Vector3d ReferenceOptimum(int n, const TriangulationView* v, Eigen::Vector3d X,
                                 double* residual_px) {
  for (int it = 0; it < 30; ++it) {
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) {
      Eigen::Vector2d px;
      Eigen::Matrix<double, 2, 3> J;
      EXPECT_TRUE(ProjectWithJacobian(*v[i].cam_from_world, v[i].intrinsics, X, &px, &J, nullptr));
      H += v[i].weight * J.transpose() * J;
      g += v[i].weight * J.transpose() * (px - v[i].pixel);
    }
    X -= H.ldlt().solve(g);
  }
  for (int i = 0; i < n; ++i) {
    Eigen::Vector2d px;
    ProjectWithJacobian(*v[i].cam_from_world, v[i].intrinsics, X, &px, nullptr, nullptr);
    residual_px[i] = (px - v[i].pixel).norm();
  }
  return X;
}

TEST(RefinePoint, StopsWithinTheStepToleranceOfTheOptimum) {
  // The early stop (predicted next step below the tolerance) must land within the tolerance of
  // the point Gauss-Newton converges to, for well (5 views) and
  // poorly (2 opposite views) conditioned points, noise up to 1 px and down-weighted views.
  for (const int cams : {2, 3, 5}) {
    std::vector<Eigen::Vector2d> angles;
    auto rig = testing::MakeRig(cams, &angles);
    std::mt19937 rng(11 + cams);
    std::uniform_real_distribution<double> u(-700, 700);
    std::vector<std::array<double, 7>> intr(rig.size());
    std::vector<Rigidd> poses(rig.size());
    double worst = 0;
    int early = 0, more = 0;
    for (int k = 0; k < 300; ++k) {
      const double sigma = (k % 3 == 0) ? 1.0 : 0.2;
      std::normal_distribution<double> noise(0, sigma);
      const Eigen::Vector3d X(u(rng), u(rng), 1000 + u(rng));
      TriangulationView views[5];
      Eigen::Vector3d c[5], d[5];
      double w[5];
      for (int i = 0; i < cams; ++i) {
        rig[i].SetAngles(angles[i].x(), angles[i].y());
        poses[i] = rig[i].cam_from_world();
        intr[i] = rig[i].intrinsics().ToParams();
        Eigen::Vector2d px;
        ASSERT_TRUE(Project(rig[i].intrinsics(), poses[i] * X, &px));
        px += Eigen::Vector2d(noise(rng), noise(rng));
        w[i] = (i == 0 && k % 2) ? 0.25 : 1.0;
        views[i] = {&poses[i], intr[i].data(), px, w[i]};
        Eigen::Vector3d ray;
        ASSERT_TRUE(Unproject(rig[i].intrinsics(), px, &ray));
        c[i] = rig[i].Center();
        d[i] = poses[i].R.transpose() * ray;
      }
      Eigen::Vector3d P;
      ASSERT_TRUE(TriangulateRays(cams, c, d, w, &P));
      // Also from starts 3 and 20 mm off the linear point (one step is then not enough).
      const double off[3] = {0.0, 3.0, 20.0};
      P += off[(k / 3) % 3] * Eigen::Vector3d(0.6, -0.48, 0.64);
      double res[5], res_ref[5];
      const Eigen::Vector3d Q = ReferenceOptimum(cams, views, P, res_ref);
      const RefineResult r = RefinePoint(cams, views, &P, res);
      ASSERT_TRUE(r.ok);
      early += r.iterations == 1;
      more += r.iterations >= 2;
      worst = std::max(worst, (P - Q).norm());
      for (int i = 0; i < cams; ++i) EXPECT_NEAR(res[i], res_ref[i], 1e-5);
    }
    EXPECT_LT(worst, 1e-3) << cams << " cameras";
    EXPECT_GT(early, 0) << cams << " cameras";  // the early stop does happen ...
    EXPECT_GT(more, 0) << cams << " cameras";   // ... and does not when it would be wrong
  }
}

}  // namespace
}  // namespace ptm

#include "ptm/skeleton/skeleton.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

#include <Eigen/Geometry>

#include "ptm/label/labeler.h"
#include "ptm/label/scenes.h"
#include "ptm/skeleton/synthetic.h"

namespace ptm::skeleton {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

std::vector<RotationSequence> AllSequences() {
  std::vector<RotationSequence> out;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      for (int c = 0; c < 3; ++c)
        if (a != b && b != c) out.push_back(RotationSequence{{a, b, c}});
  return out;
}

TEST(DecomposeAngles, RecoversEverySequenceExactly) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ASSERT_EQ(AllSequences().size(), 12u);
  for (const RotationSequence& seq : AllSequences()) {
    for (int trial = 0; trial < 200; ++trial) {
      Eigen::Vector3d q(3.1 * u(rng), 1.5 * u(rng), 3.1 * u(rng));
      if (seq.proper()) q[1] = 1.55 + 1.5 * u(rng);  // (0, pi)
      const AnglesResult r = DecomposeAngles(ComposeAngles(q, seq), seq);
      EXPECT_FALSE(r.gimbal);
      EXPECT_LT((r.angles_rad - q).norm(), 1e-9) << seq.Name() << " " << q.transpose();
    }
  }
}

TEST(DecomposeAngles, MatchesTheNamedIntrinsicSequence) {
  // ZXY: R = Rz(a) Rx(b) Ry(c), written out by hand.
  const double a = 0.3, b = -0.4, c = 1.1;
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(b, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(c, Eigen::Vector3d::UnitY()))
                                .toRotationMatrix();
  const AnglesResult r = DecomposeAngles(R, ParseSequence("zxy"));
  EXPECT_NEAR(r.angles_rad[0], a, 1e-12);
  EXPECT_NEAR(r.angles_rad[1], b, 1e-12);
  EXPECT_NEAR(r.angles_rad[2], c, 1e-12);
  EXPECT_EQ(ParseSequence("YXY").Name(), "YXY");
  EXPECT_THROW(ParseSequence("ZZY"), std::invalid_argument);
  EXPECT_THROW(ParseSequence("ZX"), std::invalid_argument);
}

TEST(DecomposeAngles, GimbalLockHoldsTheFirstAngle) {
  for (const RotationSequence& seq : AllSequences()) {
    const Eigen::Vector3d q(0.7, seq.proper() ? 0.0 : 90 * kDeg, -0.2);
    const Eigen::Matrix3d R = ComposeAngles(q, seq);
    const Eigen::Vector3d prev(0.5, q[1], 0.0);
    const AnglesResult r = DecomposeAngles(R, seq, &prev, 1e-6);
    EXPECT_TRUE(r.gimbal) << seq.Name();
    EXPECT_NEAR(r.angles_rad[0], 0.5, 1e-12) << seq.Name();
    EXPECT_LT((ComposeAngles(r.angles_rad, seq) - R).norm(), 1e-9) << seq.Name();
  }
}

TEST(DecomposeAngles, ContinuousAcross180AndThroughTheMiddleSingularity) {
  const RotationSequence seq = ParseSequence("ZXY");
  // First angle turning past +-180 deg: no 360 deg jump, it keeps growing.
  Eigen::Vector3d prev;
  for (int k = 0; k <= 80; ++k) {
    const Eigen::Vector3d q(k * 5 * kDeg, 0.2, -0.1);
    const AnglesResult r = DecomposeAngles(ComposeAngles(q, seq), seq, k ? &prev : nullptr);
    EXPECT_LT((r.angles_rad - q).norm(), 1e-9) << k;
    prev = r.angles_rad;
  }
  EXPECT_NEAR(prev[0], 400 * kDeg, 1e-9);
  // Middle angle sweeping through 90 deg (where the principal solution flips a and c by 180).
  for (int k = 0; k <= 60; ++k) {
    const Eigen::Vector3d q(0.3, (60 + k) * kDeg, 0.4);
    const AnglesResult r = DecomposeAngles(ComposeAngles(q, seq), seq, k ? &prev : nullptr);
    if (k != 30) {  // at 90 deg only a + c is defined
      EXPECT_LT((r.angles_rad - q).norm(), 1e-6) << k;
    }
    EXPECT_LT((ComposeAngles(r.angles_rad, seq) - ComposeAngles(q, seq)).norm(), 1e-9) << k;
    prev = r.angles_rad;
  }
  EXPECT_NEAR(prev[1], 120 * kDeg, 1e-9);
}

TEST(DecomposeAngles, FarFromGimbalLockThePrincipalBranchReturns) {
  const RotationSequence seq = ParseSequence("ZXY");
  const Eigen::Vector3d q(0.3, 20 * kDeg, 0.4);
  // A previous frame on the other branch (a wrong pose): the principal solution, 2 pi shifted.
  const Eigen::Vector3d other(0.3 + 3.14159265358979, 160 * kDeg, 0.4 + 3.14159265358979);
  const AnglesResult r = DecomposeAngles(ComposeAngles(q, seq), seq, &other);
  EXPECT_NEAR(r.angles_rad[1], q[1], 1e-9);
  EXPECT_LT((ComposeAngles(r.angles_rad, seq) - ComposeAngles(q, seq)).norm(), 1e-9);
}

TEST(FitHingeAxis, RecoversAHingeAndTellsABallJoint) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Matrix3d Rb0 = label::RandomRotation(rng);
  const Eigen::Vector3d axis_a = Eigen::Vector3d(0.2, 0.9, -0.1).normalized();
  std::vector<Eigen::Matrix3d> ra, rb, rball;
  for (int f = 0; f < 200; ++f) {
    const Eigen::Matrix3d Ra = label::RandomRotation(rng);
    ra.push_back(Ra);
    rb.push_back(Ra * Eigen::AngleAxisd(1.2 * u(rng), axis_a).toRotationMatrix() * Rb0);
    rball.push_back(Ra * Eigen::AngleAxisd(0.8 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized())
                             .toRotationMatrix() * Rb0);
  }
  const auto h = FitHingeAxis(ra.data(), rb.data(), 200);
  ASSERT_TRUE(h.has_value());
  EXPECT_GT(std::abs(h->axis_a.dot(axis_a)), 1 - 1e-9);
  EXPECT_GT(std::abs(h->axis_b.dot(Rb0.transpose() * axis_a)), 1 - 1e-9);
  EXPECT_LT(h->ratio, 1e-6);
  const auto ball = FitHingeAxis(ra.data(), rball.data(), 200);
  ASSERT_TRUE(ball.has_value());
  EXPECT_GT(ball->ratio, 0.3);
  EXPECT_FALSE(FitHingeAxis(ra.data(), rb.data(), 10).has_value());
}

class Body15 : public ::testing::Test {
 protected:
  void SetUp() override {
    model_ = MakeBody15(7, &hinges_);
    SkeletonOptions opt;
    opt.hinges = hinges_;
    opt.sequences = {{"lupperarm", "YXY"}, {"rupperarm", "YXY"}};
    sk_ = BuildSkeleton(model_, opt);
  }
  std::vector<Eigen::Vector3d> RandomAngles(std::mt19937_64& rng, double scale) const {
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<Eigen::Vector3d> q(sk_.num_bones());
    for (int b = 0; b < sk_.num_bones(); ++b) {
      q[b] = scale * Eigen::Vector3d(u(rng), u(rng), u(rng));
      if (sk_.bones[b].sequence.proper()) q[b][1] = 0.5 + 0.4 * std::abs(u(rng));
      if (sk_.bones[b].kind == JointKind::kHinge) q[b] = Eigen::Vector3d(q[b][0], 0, 0);
    }
    return q;
  }
  std::vector<std::pair<std::string, HingeAxis>> hinges_;
  label::BodyModel model_;
  Skeleton sk_;
};

TEST_F(Body15, TreeFramesAndLengths) {
  ASSERT_EQ(sk_.num_bones(), 15);
  EXPECT_EQ(sk_.bones[0].name, "pelvis");
  for (int b = 1; b < 15; ++b) EXPECT_LT(sk_.bones[b].parent, b);
  EXPECT_EQ(sk_.bones[sk_.FindBone("lshank")].kind, JointKind::kHinge);
  EXPECT_EQ(sk_.bones[sk_.FindBone("lthigh")].kind, JointKind::kBall);
  EXPECT_NEAR(sk_.bones[sk_.FindBone("lthigh")].length_mm, 430.0, 1e-9);
  // Rest pose (all angles zero relative to the model's own rest): the part poses of the generator.
  std::vector<Eigen::Vector3d> zero(15, Eigen::Vector3d::Zero());
  const auto rest = PosesFromAngles(sk_, Eigen::Vector3d(0, 0, 1000), zero);
  // Segment axes at rest: pelvis Y up, Z to the right (-Y of the lab here), X forward.
  const Eigen::Matrix3d pelvis = rest[0].world_from_part.rotation * sk_.bones[0].part_from_segment;
  EXPECT_LT((pelvis.col(1) - Eigen::Vector3d::UnitZ()).norm(), 1e-9);
  EXPECT_LT((pelvis.col(2) + Eigen::Vector3d::UnitY()).norm(), 1e-9);
  const int ls = sk_.FindBone("lshank");
  const Eigen::Matrix3d shank = rest[sk_.bones[ls].part].world_from_part.rotation * sk_.bones[ls].part_from_segment;
  EXPECT_LT((shank.col(2) + Eigen::Vector3d::UnitY()).norm(), 1e-9);  // the knee axis, pointing right
  SkeletonOptions bad;
  bad.root = "nose";
  EXPECT_THROW(BuildSkeleton(model_, bad), std::invalid_argument);
}

TEST_F(Body15, KnownAnglesRecoveredExactly) {
  std::mt19937_64 rng(11);
  SkeletonSolver solver(sk_);
  for (int f = 0; f < 50; ++f) {
    const auto q = RandomAngles(rng, 1.0);
    const auto poses = PosesFromAngles(sk_, Eigen::Vector3d(100, -50, 990), q);
    solver.Reset();
    SkeletonFrame out;
    solver.Solve(poses.data(), &out);
    EXPECT_EQ(out.num_estimated, 0);
    for (int b = 0; b < 15; ++b) {
      ASSERT_TRUE(out.bones[b].valid);
      EXPECT_LT((out.bones[b].angles_rad - q[b]).norm(), 1e-9) << sk_.bones[b].name;
    }
  }
}

TEST_F(Body15, MissingShankGetsEstimatedAngles) {
  std::mt19937_64 rng(5);
  SkeletonSolver solver(sk_);
  auto q = RandomAngles(rng, 0.4);
  SkeletonFrame out;
  solver.Solve(PosesFromAngles(sk_, Eigen::Vector3d(0, 0, 1000), q).data(), &out);
  const int ls = sk_.FindBone("lshank"), lf = sk_.FindBone("lfoot");
  double worst = 0;
  for (int f = 0; f < 20; ++f) {
    for (auto& a : q) a += 0.02 * Eigen::Vector3d::Ones();  // about 1 deg per frame on every axis
    q[ls] = Eigen::Vector3d(q[ls][0], 0, 0);
    auto poses = PosesFromAngles(sk_, Eigen::Vector3d(0, 0, 1000), q);
    poses[sk_.bones[ls].part].found = false;
    solver.Solve(poses.data(), &out);
    ASSERT_TRUE(out.bones[ls].valid);
    EXPECT_TRUE(out.bones[ls].estimated);
    EXPECT_FALSE(out.bones[lf].estimated);
    EXPECT_EQ(out.num_estimated, 1);
    EXPECT_GT(out.iterations, 0);
    worst = std::max(worst, std::abs(out.bones[ls].angles_rad[0] - q[ls][0]));
  }
  // Thigh and foot pin the shank's two joints: the flexion is found to well under a degree.
  EXPECT_LT(worst, 0.5 * kDeg);
}

TEST_F(Body15, LostLimbEndCoastsAndUnlinkedGroupIsInvalid) {
  std::mt19937_64 rng(9);
  SkeletonSolver solver(sk_);
  const auto q = RandomAngles(rng, 0.4);
  SkeletonFrame out;
  solver.Solve(PosesFromAngles(sk_, Eigen::Vector3d(0, 0, 1000), q).data(), &out);
  auto poses = PosesFromAngles(sk_, Eigen::Vector3d(0, 0, 1000), q);
  const int lh = sk_.FindBone("lhand"), lfa = sk_.FindBone("lforearm");
  poses[sk_.bones[lh].part].found = false;
  poses[sk_.bones[lfa].part].found = false;
  solver.Solve(poses.data(), &out);
  ASSERT_TRUE(out.bones[lh].valid && out.bones[lfa].valid);
  EXPECT_TRUE(out.bones[lh].estimated && out.bones[lfa].estimated);
  EXPECT_LT((out.bones[lfa].angles_rad - q[lfa]).norm(), 1e-6);  // held at the previous frame's
  std::vector<PartPose> none(sk_.num_parts);
  solver.Solve(none.data(), &out);
  for (const auto& b : out.bones) EXPECT_FALSE(b.valid);
}

TEST_F(Body15, LabeledFrameToAnglesLikeTheLiveStage) {
  // Markers of a posed body, shuffled, labeled by the labeler, its part poses into the solver.
  std::mt19937_64 rng(21);
  const auto q = RandomAngles(rng, 0.3);
  const auto truth = PosesFromAngles(sk_, Eigen::Vector3d(0, 0, 1000), q);
  std::vector<Eigen::Vector3d> world;
  for (int p = 0; p < model_.num_parts(); ++p)
    for (const auto& v : model_.parts[p].local_mm) world.push_back(truth[p].world_from_part * v);
  const label::Scene scene = label::MakeScene(world, rng, 0.0, 0, 0.0);
  label::Labeler labeler(model_, label::LabelerOptions{});
  const label::LabelResult result = labeler.Label(scene.xyz.data(), scene.num_points());
  std::vector<PartPose> poses;
  PosesFromLabel(result, &poses);
  ASSERT_EQ(static_cast<int>(poses.size()), model_.num_parts());
  SkeletonSolver solver(sk_);
  SkeletonFrame out;
  solver.Solve(poses.data(), &out);
  for (int b = 0; b < sk_.num_bones(); ++b) {
    ASSERT_TRUE(out.bones[b].valid) << sk_.bones[b].name;
    EXPECT_FALSE(out.bones[b].estimated);
    EXPECT_LT((out.bones[b].angles_rad - q[b]).norm(), 1e-6) << sk_.bones[b].name;
  }
}

}  // namespace
}  // namespace ptm::skeleton

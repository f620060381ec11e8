#include "ptm/label/body_model.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

namespace ptm::label {
namespace {

BodyModel TwoParts() {
  BodyModel m;
  m.marker_names = {"A", "B", "C", "D", "E", "F", "X"};
  m.parts.push_back({"upper", {0, 1, 2}, {{0, 0, 0}, {100, 0, 0}, {0, 70, 0}}, 4.0, {}});
  m.parts.push_back({"lower", {2, 3, 4, 5}, {{0, 0, 0}, {90, 10, 0}, {0, 120, 5}, {30, 40, 60}}, 4.0, {}});
  m.links.push_back({0, 1, {{0, 3, 50.0, 80.0}}, {}});
  m.extras.push_back({6, {{0, 1, 10.0, 20.0}, {1, 4, 30.0, 40.0}}});
  return m;
}

std::string Why(const BodyModel& m) {
  std::string why;
  EXPECT_FALSE(m.IsValid(&why));
  return why;
}

TEST(BodyModel, ValidModelPasses) {
  std::string why;
  EXPECT_TRUE(TwoParts().IsValid(&why)) << why;
  EXPECT_NO_THROW(TwoParts().Check());
}

TEST(BodyModel, TooFewMarkersNamesPart) {
  BodyModel m = TwoParts();
  m.parts[0].markers.pop_back();
  m.parts[0].local_mm.pop_back();
  m.marker_names.pop_back();  // keep counts consistent; C becomes only in 'lower'
  m.extras.clear();
  const std::string why = Why(m);
  EXPECT_NE(why.find("part 'upper'"), std::string::npos) << why;
  EXPECT_NE(why.find("at least 3"), std::string::npos) << why;
  EXPECT_THROW(m.Check(), std::invalid_argument);
}

TEST(BodyModel, CollinearNamesPartAndMarkers) {
  BodyModel m = TwoParts();
  m.parts[0].local_mm = {{0, 0, 0}, {100, 0, 0}, {40, 0, 0}};
  const std::string why = Why(m);
  EXPECT_NE(why.find("part 'upper'"), std::string::npos) << why;
  EXPECT_NE(why.find("collinear"), std::string::npos) << why;
  EXPECT_NE(why.find("'A'"), std::string::npos) << why;
}

TEST(BodyModel, DuplicateMarkerName) {
  BodyModel m = TwoParts();
  m.marker_names[1] = "A";
  EXPECT_NE(Why(m).find("duplicate marker name 'A'"), std::string::npos);
}

TEST(BodyModel, LinkToUnknownPart) {
  BodyModel m = TwoParts();
  m.links[0].part_b = 7;
  EXPECT_NE(Why(m).find("unknown part"), std::string::npos);
}

TEST(BodyModel, LinkMarkerMustBelongToPart) {
  BodyModel m = TwoParts();
  m.links[0].bands[0].marker_b = 0;  // 'A' is in 'upper', not 'lower'
  const std::string why = Why(m);
  EXPECT_NE(why.find("'A' is not in part 'lower'"), std::string::npos) << why;
}

TEST(BodyModel, MarkerInNoPart) {
  BodyModel m = TwoParts();
  m.extras.clear();
  EXPECT_NE(Why(m).find("'X' is in no part"), std::string::npos);
}

TEST(BodyModel, InvalidBand) {
  BodyModel m = TwoParts();
  m.links[0].bands[0].min_mm = 90.0;
  EXPECT_NE(Why(m).find("invalid band"), std::string::npos);
}

TEST(BodyModel, InvalidJointNamesTheLink) {
  BodyModel m = TwoParts();
  m.links[0].joints.push_back({Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(4, 5, 6), 0.0});
  std::string why = Why(m);
  EXPECT_NE(why.find("link 'upper'-'lower'"), std::string::npos) << why;
  EXPECT_NE(why.find("joint tolerance_mm must be > 0"), std::string::npos) << why;
  m.links[0].joints[0].tolerance_mm = 5.0;
  m.links[0].joints[0].local_b(1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(Why(m).find("non-finite"), std::string::npos);
  m.links[0].joints[0].local_b(1) = 5.0;
  EXPECT_TRUE(m.IsValid(&why)) << why;
}

TEST(BodyModel, SharedMarkerAllowed) {
  // 'C' is in both parts (a joint marker).
  std::string why;
  EXPECT_TRUE(TwoParts().IsValid(&why)) << why;
}

TEST(BodyModel, LearnedFieldsDefaultToUnknownAndValid) {
  const BodyModel m = TwoParts();
  EXPECT_TRUE(m.parts[0].marker_sigma_mm.empty());
  EXPECT_TRUE(m.parts[0].marker_seen.empty());
  EXPECT_EQ(m.parts[0].up_kappa, 0.0);
  EXPECT_EQ(m.links[0].rel_kappa, 0.0);
  EXPECT_EQ(m.up, Eigen::Vector3d::UnitZ());
  std::string why;
  EXPECT_TRUE(m.IsValid(&why)) << why;
}

TEST(BodyModel, InvalidNoiseModelNamesPartAndMarker) {
  BodyModel m = TwoParts();
  m.parts[0].marker_sigma_mm = {1.0, 2.0};
  std::string why = Why(m);
  EXPECT_NE(why.find("part 'upper': 2 marker sigmas for 3 markers"), std::string::npos) << why;
  m.parts[0].marker_sigma_mm = {1.0, 0.0, 2.0};
  why = Why(m);
  EXPECT_NE(why.find("marker 'B' has marker_sigma_mm"), std::string::npos) << why;
  m.parts[0].marker_sigma_mm = {1.0, 1.5, 2.0};
  m.parts[0].marker_seen = {1.0, 1.2, 0.5};
  why = Why(m);
  EXPECT_NE(why.find("marker 'B' has marker_seen"), std::string::npos) << why;
  m.parts[0].marker_seen = {1.0, 0.0, 0.5};
  EXPECT_TRUE(m.IsValid(&why)) << why;
}

TEST(BodyModel, InvalidPriorsNamed) {
  BodyModel m = TwoParts();
  m.parts[1].up_kappa = 5.0;  // up_local still zero
  EXPECT_NE(Why(m).find("part 'lower': up_local must be a unit vector"), std::string::npos);
  m.parts[1].up_local = Eigen::Vector3d(0, 0.6, 0.8);
  std::string why;
  EXPECT_TRUE(m.IsValid(&why)) << why;
  m.parts[1].up_kappa = -1.0;
  EXPECT_NE(Why(m).find("up_kappa must be >= 0"), std::string::npos);
  m.parts[1].up_kappa = 5.0;
  m.links[0].rel_kappa = 3.0;  // rel_rotation still zero
  EXPECT_NE(Why(m).find("link 'upper'-'lower': rel_rotation must be a unit quaternion"), std::string::npos);
  m.links[0].rel_rotation = Eigen::Vector4d(1, 0, 0, 0);
  EXPECT_TRUE(m.IsValid(&why)) << why;
  m.links[0].rel_kappa = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(Why(m).find("rel_kappa must be >= 0"), std::string::npos);
  m.links[0].rel_kappa = 3.0;
  m.links[0].joints.push_back({Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(4, 5, 6), 5.0});
  m.links[0].joints[0].sigma_mm = -0.5;
  EXPECT_NE(Why(m).find("joint sigma_mm must be >= 0"), std::string::npos);
  m.links[0].joints[0].sigma_mm = 1.5;
  m.up = Eigen::Vector3d(0, 2, 0);
  EXPECT_NE(Why(m).find("up must be a unit vector"), std::string::npos);
  m.up = Eigen::Vector3d(0, -1, 0);
  EXPECT_TRUE(m.IsValid(&why)) << why;
}

// An isosceles triangle, symmetric about its part x axis, standing in the lab's x-z plane.
PartModel UprightTriangle(double up_kappa) {
  PartModel p{"prop", {0, 1, 2}, {{0, 0, -50}, {0, 0, 50}, {120, 0, 0}}, 4.0, {}};
  p.up_local = Eigen::Vector3d::UnitZ();
  p.up_kappa = up_kappa;
  return p;
}

TEST(PoseLogPrior, SymmetricTriangleTurnedAboutItsAxisScoresLower) {
  const PartModel p = UprightTriangle(50.0);
  const Eigen::Matrix3d upright = Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d turned = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  // The turned triangle puts its vertices where the upright one has them (A and B swapped), so
  // the points alone cannot tell the two apart.
  EXPECT_LT((turned * p.local_mm[0] - upright * p.local_mm[1]).norm(), 1e-9);
  EXPECT_LT((turned * p.local_mm[2] - upright * p.local_mm[2]).norm(), 1e-9);
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  const double a = PoseLogPrior(p, upright, up), b = PoseLogPrior(p, turned, up);
  EXPECT_GT(a, 0.0);  // more likely than a uniformly random orientation
  EXPECT_NEAR(a - b, 2.0 * p.up_kappa, 1e-9);
  // Tilted by 10 degrees it is still far more likely than turned over.
  const Eigen::Matrix3d tilted = Eigen::AngleAxisd(10 * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_GT(PoseLogPrior(p, tilted, up), b + 90.0);
  EXPECT_LT(PoseLogPrior(p, tilted, up), a);
  // The score refers to the given up: with a Y-up lab the same pose is lying on its side.
  EXPECT_NEAR(PoseLogPrior(p, upright, Eigen::Vector3d::UnitY()), a - p.up_kappa, 1e-9);
}

TEST(PoseLogPrior, ZeroKappaGivesZero) {
  const PartModel p = UprightTriangle(0.0);
  const Eigen::Matrix3d turned = Eigen::AngleAxisd(2.0, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  EXPECT_EQ(PoseLogPrior(p, turned, Eigen::Vector3d::UnitZ()), 0.0);
  EXPECT_EQ(PoseLogPrior(UprightTriangle(0.0), Eigen::Matrix3d::Identity(), Eigen::Vector3d::UnitZ()), 0.0);
}

TEST(PoseLogPrior, IsADensityRelativeToUniform) {
  // The mean of exp(log prior) over uniformly distributed up directions is 1: the density of
  // c = up_local . u under the uniform sphere is 1/2 on [-1, 1].
  for (double kappa : {1e-5, 0.3, 4.0, 60.0, 800.0}) {
    const PartModel p = UprightTriangle(kappa);
    const int n = 20000;
    double mean = 0.0;
    for (int i = 0; i < n; ++i) {
      const double c = -1.0 + 2.0 * (i + 0.5) / n;
      const Eigen::Vector3d up(std::sqrt(1 - c * c), 0, c);  // R = I: u = up
      mean += std::exp(PoseLogPrior(p, Eigen::Matrix3d::Identity(), up)) / n;
    }
    EXPECT_NEAR(mean, 1.0, 1e-3) << "kappa " << kappa;
  }
}

LinkModel LinkWithMean(const Eigen::Quaterniond& q, double kappa) {
  LinkModel link{0, 1, {}, {}};
  link.rel_rotation = Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
  link.rel_kappa = kappa;
  return link;
}

TEST(RelativeRotationLogPrior, FootPointingBackwardsScoresLower) {
  // Shank (a) to foot (b): the foot's mean is pitched 20 degrees about the ankle's y axis.
  const Eigen::Quaterniond mean(Eigen::AngleAxisd(0.35, Eigen::Vector3d::UnitY()));
  const LinkModel link = LinkWithMean(mean, 40.0);
  const Eigen::Matrix3d ra = Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, -0.4, 1).normalized()).toRotationMatrix();
  const Eigen::Matrix3d at_mean = ra * mean.toRotationMatrix();
  const Eigen::Matrix3d backwards = ra * Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()) * mean.toRotationMatrix();
  const double best = RelativeRotationLogPrior(link, ra, at_mean);
  EXPECT_NEAR(best, 40.0 - LogMatrixFisherNormalizer(40.0), 1e-9);
  EXPECT_GT(best, 0.0);
  EXPECT_NEAR(best - RelativeRotationLogPrior(link, ra, backwards), 2.0 * 40.0, 1e-9);
  // Only the relative rotation counts: the same two parts turned together score the same.
  const Eigen::Matrix3d w = Eigen::AngleAxisd(-1.1, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  const Eigen::Matrix3d off = ra * Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()) * mean.toRotationMatrix();
  EXPECT_NEAR(RelativeRotationLogPrior(link, w * ra, w * off), RelativeRotationLogPrior(link, ra, off), 1e-9);
  EXPECT_NEAR(RelativeRotationLogPrior(link, ra, off), best - 40.0 * (1 - std::cos(0.2)), 1e-9);
  EXPECT_EQ(RelativeRotationLogPrior(LinkWithMean(mean, 0.0), ra, backwards), 0.0);
  EXPECT_EQ(RelativeRotationLogPrior(LinkModel{0, 1, {}, {}}, ra, backwards), 0.0);
}

TEST(RelativeRotationLogPrior, IsADensityRelativeToHaar) {
  // Under the Haar measure the rotation angle has density (1 - cos t) / pi on [0, pi]; the mean
  // of exp(log prior) over it is 1, on both sides of the normaliser's switch to its expansion.
  for (double kappa : {0.2, 3.0, 49.9, 50.1, 400.0}) {
    const LinkModel link = LinkWithMean(Eigen::Quaterniond::Identity(), kappa);
    const int n = 20000;
    double mean = 0.0;
    for (int i = 0; i < n; ++i) {
      const double t = M_PI * (i + 0.5) / n;
      const Eigen::Matrix3d rb = Eigen::AngleAxisd(t, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      mean += std::exp(RelativeRotationLogPrior(link, Eigen::Matrix3d::Identity(), rb)) * (1 - std::cos(t)) / n;
    }
    EXPECT_NEAR(mean, 1.0, 1e-3) << "kappa " << kappa;
  }
}

}  // namespace
}  // namespace ptm::label

#include "ptm/label/body_model.h"

#include <limits>
#include <stdexcept>
#include <string>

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

}  // namespace
}  // namespace ptm::label

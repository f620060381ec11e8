// LabelerOptions: set by name, Check() naming the field.
#include "ptm/label/labeler.h"

#include <cmath>
#include <string>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "ptm/label/labeler_test_util.h"
#include "ptm/label/scenes.h"

namespace ptm::label {
namespace {

TEST(LabelerOptions, SetByName) {
  LabelerOptions o;
  std::string why;
  EXPECT_TRUE(SetLabelerOption(&o, "continuity", 0, &why)) << why;
  EXPECT_FALSE(o.continuity);
  EXPECT_TRUE(SetLabelerOption(&o, "max_nodes", 5000, &why)) << why;
  EXPECT_EQ(o.max_nodes, 5000);
  EXPECT_TRUE(SetLabelerOption(&o, "track_coast_frames", 5, &why)) << why;
  EXPECT_EQ(o.track_coast_frames, 5);
  EXPECT_TRUE(SetLabelerOption(&o, "ambiguity_margin", 0.45, &why)) << why;
  EXPECT_DOUBLE_EQ(o.ambiguity_margin, 0.45);
  EXPECT_FALSE(SetLabelerOption(&o, "continuity", 2, &why));
  EXPECT_NE(why.find("continuity"), std::string::npos) << why;
  EXPECT_FALSE(SetLabelerOption(&o, "min_found", 3.5, &why));
  EXPECT_NE(why.find("whole number"), std::string::npos) << why;
  EXPECT_FALSE(SetLabelerOption(&o, "track_radius_mm", std::nan(""), &why));
  EXPECT_FALSE(SetLabelerOption(&o, "continuty", 1, &why));
  EXPECT_NE(why.find("'continuty'"), std::string::npos) << why;
  EXPECT_NE(why.find(" continuity"), std::string::npos) << why;
  // Every name is a field of its kind: each set to 1.
  LabelerOptions ones;
  for (const std::string& name : LabelerOptionNames()) {
    EXPECT_TRUE(SetLabelerOption(&ones, name, 1, &why)) << name << ": " << why;
  }
  EXPECT_TRUE(ones.min_found == 1 && ones.max_nodes == 1 && ones.track_radius_mm == 1.0 && ones.bidirectional &&
              ones.all_triangles && ones.isolated_max_rms_mm == 1.0 && ones.continuity && ones.widen_factor == 1.0 &&
              ones.isolated_supported_max_rms_mm == 1.0 && ones.continuity_coast_frames == 1);
  EXPECT_FALSE(ones.IsValid(&why));  // min_found 1: the ranges are Check()'s
  EXPECT_EQ(LabelerOptionNames().size(), 34u);
}

TEST(LabelerOptions, CheckNamesField) {
  LabelerOptions o;
  o.min_found = 2;
  try {
    o.Check();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("min_found"), std::string::npos);
  }
}

}  // namespace
}  // namespace ptm::label

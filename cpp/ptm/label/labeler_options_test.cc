// LabelerOptions: Check() naming the field (set by name: the binding, cpp/bindings/options.h).
#include "ptm/label/labeler.h"

#include <cmath>
#include <string>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "ptm/label/labeler_test_util.h"
#include "ptm/label/scenes.h"

namespace ptm::label {
namespace {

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

// LabelBatch offline: the forward and backward passes and their merge (bidirectional).
#include "ptm/label/labeler.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "ptm/label/labeler_test_util.h"
#include "ptm/label/scenes.h"

namespace ptm::label {
namespace {

TEST(Labeler, BidirectionalLabelsAClusterBeforeItsNeighbourAppears) {
  // Frames 0-5: the isosceles shank alone (its symmetric pair is ambiguous); frames 6-11: with
  // its thigh. Forward, the first frames stay partly unlabeled; backward, tracking carries the
  // resolved shank back to frame 0. The merge labels every frame, for any pool size.
  const BodyModel m = ThighAndIsoscelesShank(true);
  const RigidTransform shank = KneeBentShank();
  const int nf = 12, n = 7;
  std::vector<double> xyz(static_cast<size_t>(nf) * n * 3, std::nan(""));
  for (int f = 0; f < nf; ++f) {
    const Eigen::Vector3d drift(2.0 * f, -1.0 * f, 0.5 * f);
    double* row = xyz.data() + static_cast<size_t>(f) * n * 3;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d w = shank * m.parts[1].local_mm[k] + drift;
      std::copy(w.data(), w.data() + 3, row + 3 * k);
    }
    if (f >= 6)
      for (int k = 0; k < 4; ++k) {
        const Eigen::Vector3d w = m.parts[0].local_mm[k] + drift;
        std::copy(w.data(), w.data() + 3, row + 3 * (3 + k));
      }
  }
  const std::vector<int> shank_only = {4, 5, 6, -1, -1, -1, -1}, both = {4, 5, 6, 0, 1, 2, 3};
  LabelerOptions fwd_opt;
  fwd_opt.use_prior = true;
  LabelerOptions bi = fwd_opt;
  bi.bidirectional = true;
  const auto fwd = Labeler(m, fwd_opt).LabelBatch(xyz.data(), nf, n);
  EXPECT_EQ(fwd[0].assignment, (std::vector<int>{4, -1, -1, -1, -1, -1, -1}));
  EXPECT_EQ(fwd[11].assignment, both);
  for (const int threads : {1, 2}) {
    bi.num_threads = threads;
    const auto out = Labeler(m, bi).LabelBatch(xyz.data(), nf, n);
    for (int f = 0; f < nf; ++f) {
      EXPECT_EQ(out[f].assignment, f < 6 ? shank_only : both) << "frame " << f << ", threads " << threads;
      EXPECT_EQ(out[f].parts[1].num_ambiguous, 0) << "frame " << f;
    }
  }
}

TEST(Labeler, MergeDirectionsKeepsAgreementDropsConflicts) {
  LabelResult f, b;
  // rows:        agree  only-f  only-b  conflict  marker 5 on two rows  neither
  f.assignment = {0,     1,      -1,     3,        5,                    -1, -1};
  b.assignment = {0,     -1,     2,      4,        -1,                   5,  -1};
  f.parts.resize(2);
  b.parts.resize(2);
  f.parts[0].found = true;
  f.parts[0].num_ambiguous = 1;  // forward left part 0 ambiguous, backward resolved it
  b.parts[0].found = true;
  b.parts[0].num_found = 3;
  f.parts[1].found = true;
  f.parts[1].num_found = 4;
  b.parts[1].found = false;
  f.estimated_markers = {6, 2};  // 2 is observed after the merge: no estimate
  f.estimated_positions = {Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(4, 5, 6)};
  b.estimated_markers = {6, 7};
  b.estimated_positions = {Eigen::Vector3d(9, 9, 9), Eigen::Vector3d(7, 8, 9)};
  f.time_us = 3;
  b.time_us = 4;
  const LabelResult r = Labeler::MergeDirections(f, b, 8);
  EXPECT_EQ(r.assignment, (std::vector<int>{0, 1, 2, -1, -1, -1, -1}));
  EXPECT_EQ(r.parts[0].num_found, 3);
  EXPECT_EQ(r.parts[1].num_found, 4);
  EXPECT_EQ(r.estimated_markers, (std::vector<int>{6, 7}));
  EXPECT_EQ(r.estimated_positions[0], Eigen::Vector3d(1, 2, 3));  // forward first
  EXPECT_EQ(r.estimated_positions[1], Eigen::Vector3d(7, 8, 9));
  EXPECT_EQ(r.time_us, 7);
}

}  // namespace
}  // namespace ptm::label

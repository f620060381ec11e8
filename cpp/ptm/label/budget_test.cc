// The work budget per frame (LabelerOptions::max_nodes): a frame built to blow up the search ends
// within it, reports it, labels nothing wrong and still labels what no hypothesis reads otherwise.
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "ptm/label/labeler.h"
#include "ptm/label/scenes.h"

namespace ptm::label {
namespace {

constexpr int kParts = 6;
constexpr int kDecoyed = 4;  // parts 0..kDecoyed-1 get congruent copies among the points
constexpr int kCopies = 8;

// Six unlinked four-marker parts, each its own random shape.
BodyModel SixParts(std::mt19937_64& rng) {
  BodyModel model;
  for (int p = 0; p < kParts; ++p) {
    PartModel part;
    part.name = "part" + std::to_string(p);
    part.local_mm = RandomPolyhedron(4, 150.0, 10.0, rng);
    part.tolerance_mm = 3.0;
    for (int v = 0; v < 4; ++v) {
      part.markers.push_back(model.num_markers());
      model.marker_names.push_back(part.name + "_" + std::to_string(v));
    }
    model.parts.push_back(part);
  }
  model.Check();
  return model;
}

// Every part once (truth: its markers), kCopies rigid copies of each decoyed part (truth -1: a
// copy fits its part as well as the part itself, so which one it is cannot be decided) and
// ghosts, clusters 400 mm apart. Without a budget the ambiguity search meets kCopies^kDecoyed
// solutions within the margin.
Scene Blowup(const BodyModel& model, std::mt19937_64& rng, int ghosts) {
  Scene s;
  std::normal_distribution<double> noise(0.0, 0.2);
  auto place = [&](int p, const Eigen::Vector3d& at, bool real) {
    const Eigen::Matrix3d r = RandomRotation(rng);
    for (int v = 0; v < 4; ++v) {
      const Eigen::Vector3d x = r * model.parts[p].local_mm[v] + at;
      for (int k = 0; k < 3; ++k) s.xyz.push_back(x[k] + noise(rng));
      s.truth.push_back(real ? model.parts[p].markers[v] : -1);
    }
  };
  for (int p = 0; p < kParts; ++p) {
    place(p, Eigen::Vector3d(400.0 * p, 0, 0), true);
    for (int c = 0; p < kDecoyed && c < kCopies; ++c) place(p, Eigen::Vector3d(400.0 * p, 400.0 * (c + 1), 0), false);
  }
  std::uniform_real_distribution<double> u(-3000.0, 3000.0);
  for (int g = 0; g < ghosts; ++g) {
    for (int k = 0; k < 3; ++k) s.xyz.push_back(u(rng) + (k == 2 ? 5000.0 : 0.0));  // far from every cluster
    s.truth.push_back(-1);
  }
  return s;
}

TEST(WorkBudget, BlownUpSearchStopsWithinItAndLabelsNothingWrong) {
  std::mt19937_64 rng(7);
  const BodyModel model = SixParts(rng);
  const Scene s = Blowup(model, rng, 20);
  for (const int64_t budget : {int64_t{50}, int64_t{300}, int64_t{1000}}) {
    LabelerOptions options;
    options.max_nodes = budget;
    Labeler labeler(model, options);
    const LabelResult r = labeler.Label(s.xyz.data(), s.num_points());
    EXPECT_LE(r.nodes, budget);
    EXPECT_FALSE(r.search_complete) << "budget " << budget;
    int labeled = 0;
    for (int k = 0; k < s.num_points(); ++k) {
      if (r.assignment[k] < 0) continue;
      ++labeled;
      EXPECT_EQ(r.assignment[k], s.truth[k]) << "point " << k << ", budget " << budget;
    }
    // The parts without copies have one reading: labeled whatever the budget. The decoyed
    // ones are ambiguous: unlabeled.
    for (int p = 0; p < kParts; ++p)
      for (int marker : model.parts[p].markers) {
        int at = -1;
        for (int k = 0; k < s.num_points(); ++k)
          if (s.truth[k] == marker) at = k;
        ASSERT_GE(at, 0);
        EXPECT_EQ(r.assignment[at], p < kDecoyed ? -1 : marker) << "part " << p << ", budget " << budget;
      }
    EXPECT_EQ(labeled, 4 * (kParts - kDecoyed));
    // Work is counted, not timed: the same frame takes the same nodes and labels.
    const LabelResult again = labeler.Label(s.xyz.data(), s.num_points());
    EXPECT_EQ(again.nodes, r.nodes);
    EXPECT_EQ(again.assignment, r.assignment);
  }
}

TEST(WorkBudget, DefaultBoundsLabelNotLabelBatch) {
  // Label() is the realtime path: its default budget cuts the blown-up frame short. LabelBatch
  // labels recorded frames with no deadline: the same frame is searched to the end.
  std::mt19937_64 rng(7);
  const BodyModel model = SixParts(rng);
  const Scene s = Blowup(model, rng, 20);
  Labeler labeler(model, LabelerOptions{});
  const LabelResult live = labeler.Label(s.xyz.data(), s.num_points());
  EXPECT_FALSE(live.search_complete);
  EXPECT_LE(live.nodes, 3000);
  const std::vector<LabelResult> batch = labeler.LabelBatch(s.xyz.data(), 1, s.num_points());
  EXPECT_TRUE(batch[0].search_complete);
  EXPECT_GT(batch[0].nodes, 3000);
  for (int k = 0; k < s.num_points(); ++k) {
    if (batch[0].assignment[k] >= 0) {
      EXPECT_EQ(batch[0].assignment[k], s.truth[k]) << "point " << k;
    }
  }
}

TEST(WorkBudget, AmpleBudgetSearchesToTheEnd) {
  // Only the parts, no copies: the search completes well within the default budget, every marker labeled.
  std::mt19937_64 rng(7);
  const BodyModel model = SixParts(rng);
  Scene s = Blowup(model, rng, 20);
  Scene plain;
  for (int k = 0; k < s.num_points(); ++k)
    if (s.truth[k] >= 0 || k >= s.num_points() - 20) {
      plain.xyz.insert(plain.xyz.end(), s.xyz.begin() + 3 * k, s.xyz.begin() + 3 * k + 3);
      plain.truth.push_back(s.truth[k]);
    }
  Labeler labeler(model, LabelerOptions{});
  const LabelResult r = labeler.Label(plain.xyz.data(), plain.num_points());
  EXPECT_TRUE(r.search_complete);
  for (int k = 0; k < plain.num_points(); ++k) EXPECT_EQ(r.assignment[k], plain.truth[k]) << "point " << k;
}

TEST(WorkBudget, ReferenceMethodStaysExhaustive) {
  // The paper as written enumerates every combination whatever the fast method's default budget.
  const Table1Case tc = MakeTable1Case(4, 36, 17);  // up to 7^6 combinations
  LabelerOptions ref;
  ref.method = Method::kReference;
  const LabelResult r = Labeler(tc.model, ref).Label(tc.scene.xyz.data(), tc.scene.num_points());
  EXPECT_TRUE(r.search_complete);
}

}  // namespace
}  // namespace ptm::label

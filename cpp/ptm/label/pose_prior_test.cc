#include "ptm/label/pose_prior.h"

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "ptm/label/labeler.h"
#include "ptm/label/scenes.h"

namespace ptm::label {
namespace {

// A prop with no links: three markers on an isosceles triangle lying flat (a wheelchair frame,
// a start block), its symmetry axis along local y. Turned about that axis it fits the same
// points with its two base markers swapped, and the lab's vertical (local +z) pointing down.
BodyModel FlatProp(double up_kappa) {
  BodyModel model;
  model.marker_names = {"apex", "left", "right"};
  PartModel prop{"prop", {0, 1, 2}, {{0, 220, 0}, {-150, 0, 0}, {150, 0, 0}}, 4.0, {}};
  prop.up_local = up_kappa > 0 ? Eigen::Vector3d(Eigen::Vector3d::UnitZ()) : Eigen::Vector3d(Eigen::Vector3d::Zero());
  prop.up_kappa = up_kappa;
  model.parts = {prop};
  model.Check();
  return model;
}

// The prop at base (then tilted by at most max_tilt_deg about local x), at a random heading
// about the vertical and a random place.
std::vector<Eigen::Vector3d> PlaceProp(const BodyModel& model, std::mt19937_64& rng, double max_tilt_deg,
                                       const Eigen::Matrix3d& base = Eigen::Matrix3d::Identity()) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double tilt = max_tilt_deg * M_PI / 180.0 * u(rng);
  const Eigen::Matrix3d r = Eigen::AngleAxisd(M_PI * u(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix() * base *
                            Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Vector3d t(1500 * u(rng), 1500 * u(rng), 400 + 300 * u(rng));
  std::vector<Eigen::Vector3d> world;
  for (const Eigen::Vector3d& x : model.parts[0].local_mm) world.push_back(r * x + t);
  return world;
}

// The priors weighed in (LabelerOptions::pose_prior_weight is 0 by default).
LabelerOptions WithPriors(double weight = 0.1) {
  LabelerOptions options;
  options.pose_prior_weight = weight;
  return options;
}

struct Count {
  int correct = 0, wrong = 0, unlabeled = 0;
};

void Tally(const Scene& s, const LabelResult& r, Count* c) {
  for (int k = 0; k < s.num_points(); ++k) {
    if (s.truth[k] < 0) {
      c->wrong += r.assignment[k] >= 0;  // a ghost labeled
    } else if (r.assignment[k] == s.truth[k]) {
      ++c->correct;
    } else if (r.assignment[k] >= 0) {
      ++c->wrong;
    } else {
      ++c->unlabeled;
    }
  }
}

Count LabelFrames(const BodyModel& model, int frames, double max_tilt_deg, uint64_t seed,
                  const LabelerOptions& options = WithPriors()) {
  Labeler labeler(model, options);
  std::mt19937_64 rng(seed);
  Count count;
  for (int f = 0; f < frames; ++f) {
    const Scene s = MakeScene(PlaceProp(model, rng, max_tilt_deg), rng, 0.0, 3, 0.3);
    Tally(s, labeler.Label(s.xyz.data(), s.num_points()), &count);
  }
  return count;
}

TEST(PosePrior, SymmetricPropIsATieWithoutItsPrior) {
  // What the prior is for: on its own, every frame of the prop is ambiguous (only the apex, the
  // same in both mappings, is labeled).
  const Count c = LabelFrames(FlatProp(0.0), 40, 10.0, 1);
  EXPECT_EQ(c.wrong, 0);
  EXPECT_EQ(c.correct, 40);
  EXPECT_EQ(c.unlabeled, 80);
}

TEST(PosePrior, SymmetricPropIsLabeledByItsVerticalPrior) {
  const Count c = LabelFrames(FlatProp(30.0), 40, 10.0, 1);
  EXPECT_EQ(c.wrong, 0);
  EXPECT_EQ(c.correct, 120);
}

TEST(PosePrior, WeightZeroIgnoresThePrior) {
  const Count c = LabelFrames(FlatProp(30.0), 40, 10.0, 1, WithPriors(0.0));
  EXPECT_EQ(c.wrong, 0);
  EXPECT_EQ(c.correct, 40);
}

TEST(PosePrior, PriorDecidesNothingAboutTheVerticalAxis) {
  // Standing on its apex, the prop's symmetry axis is the vertical: turned about it, the vertical
  // stays where it was in its frame, so the prior cannot tell the two: only the apex is labeled.
  BodyModel model = FlatProp(30.0);
  model.parts[0].up_local = Eigen::Vector3d::UnitY();
  Labeler labeler(model, WithPriors());
  std::mt19937_64 rng(2);
  Count count;
  for (int f = 0; f < 20; ++f) {
    // Local y (the symmetry axis) to world z, then any heading about the vertical.
    const Eigen::Matrix3d stand = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
    const std::vector<Eigen::Vector3d> world = PlaceProp(model, rng, 0.0, stand);
    const Scene s = MakeScene(world, rng, 0.0, 3, 0.3);
    Tally(s, labeler.Label(s.xyz.data(), s.num_points()), &count);
  }
  EXPECT_EQ(count.wrong, 0);
  EXPECT_EQ(count.correct, 20);
  EXPECT_EQ(count.unlabeled, 40);
}

TEST(PosePrior, PoseTheFitNeverSawIsStillFound) {
  // A prior only reorders candidates that fit: a pose the fit never saw (the prop on its side)
  // costs at most kMaxPriorPenaltyNats, and the prop is still found where it alone explains the
  // points.
  const BodyModel model = FlatProp(30.0);
  Labeler labeler(model, WithPriors());
  std::mt19937_64 rng(3);
  const std::vector<Eigen::Vector3d> upright = PlaceProp(model, rng, 0.0);
  const Eigen::Vector3d centre = (upright[0] + upright[1] + upright[2]) / 3.0;
  const Eigen::Matrix3d side = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  std::vector<Eigen::Vector3d> on_side;
  for (const Eigen::Vector3d& x : upright) on_side.push_back(side * (x - centre) + centre);
  const Scene s = MakeScene(on_side, rng, 0.0, 0, 0.3);
  const LabelResult r = labeler.Label(s.xyz.data(), s.num_points());
  ASSERT_TRUE(r.parts[0].found);
  EXPECT_EQ(r.parts[0].num_found, 3);
}

TEST(PosePrior, StreamKeepsTheLabelsOfTheFrameThatDecided) {
  // No prior, but a fourth marker (off the symmetry plane) is seen in the first frame only: the
  // temporal prior carries that frame's labels on through the frames where the prop is a tie.
  BodyModel model;
  model.marker_names = {"apex", "left", "right", "flag"};
  model.parts = {{"prop", {0, 1, 2, 3}, {{0, 220, 0}, {-150, 0, 0}, {150, 0, 0}, {60, 90, 120}}, 4.0, {}}};
  model.Check();
  LabelerOptions options;
  options.use_prior = true;
  Labeler labeler(model, options);
  std::mt19937_64 rng(4);
  const Eigen::Vector3d step(8.0, 3.0, 0.0);  // mm per frame
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::vector<Eigen::Vector3d> world;
  for (const Eigen::Vector3d& x : model.parts[0].local_mm) world.push_back(x + Eigen::Vector3d(0, 0, 500));
  LabelResult prior;
  Count first, rest;
  for (int f = 0; f < 60; ++f) {
    std::vector<Eigen::Vector3d> seen(world.begin(), world.begin() + (f == 0 ? 4 : 3));
    const Scene s = MakeScene(seen, rng, 0.0, 2, 0.3);
    const LabelResult r = labeler.Label(s.xyz.data(), s.num_points(), f == 0 ? nullptr : &prior);
    Tally(s, r, f == 0 ? &first : &rest);
    prior = r;
    for (Eigen::Vector3d& x : world) x = turn * x + step;
  }
  EXPECT_EQ(first.correct, 4);
  EXPECT_EQ(rest.wrong, 0);
  EXPECT_EQ(rest.correct, 59 * 3);
}

}  // namespace
}  // namespace ptm::label

#include "ptm/label/labeler_test_util.h"

#include <Eigen/Geometry>

namespace ptm::label {

void Accumulate(const BodyModel& model, const Scene& s, const LabelResult& r, Score* score) {
  std::vector<int> visible(model.num_markers(), 0);
  for (int t : s.truth)
    if (t >= 0) visible[t] = 1;
  std::vector<int> findable(model.num_markers(), 0);
  for (const PartModel& part : model.parts) {
    int v = 0;
    for (int mk : part.markers) v += visible[mk];
    if (v >= 3)
      for (int mk : part.markers) findable[mk] = 1;
  }
  for (int k = 0; k < s.num_points(); ++k) {
    if (s.truth[k] >= 0) {
      ++score->visible;
      if (r.assignment[k] == s.truth[k]) ++score->correct;
      else if (r.assignment[k] >= 0) ++score->wrong;
      if (findable[s.truth[k]]) {
        ++score->findable;
        score->findable_correct += r.assignment[k] == s.truth[k];
      }
    } else if (r.assignment[k] >= 0) {
      ++score->ghosts_labeled;
    }
  }
}

std::vector<double> Flatten(const std::vector<Eigen::Vector3d>& pts) {
  std::vector<double> xyz;
  for (const Eigen::Vector3d& p : pts) xyz.insert(xyz.end(), {p(0), p(1), p(2)});
  return xyz;
}

void RigidMove(std::vector<double>* xyz, const RigidTransform& t) {
  for (size_t k = 0; k < xyz->size(); k += 3) {
    const Eigen::Vector3d x = t * Eigen::Vector3d((*xyz)[k], (*xyz)[k + 1], (*xyz)[k + 2]);
    (*xyz)[k] = x(0);
    (*xyz)[k + 1] = x(1);
    (*xyz)[k + 2] = x(2);
  }
}

RigidTransform TrialMotion(std::mt19937_64& rng, int trial, const Eigen::Vector3d& step) {
  RigidTransform t;
  t.rotation = RandomRotation(rng);
  t.translation = trial * step;
  return t;
}

Scene SeenScene(const std::vector<Eigen::Vector3d>& world, const std::vector<int>& seen, const RigidTransform& t,
                std::mt19937_64& rng) {
  std::vector<Eigen::Vector3d> moved;
  for (int k : seen) moved.push_back(t * world[k]);
  Scene s = MakeScene(moved, rng, 0.0, 2, 0.2);
  for (int& id : s.truth)
    if (id >= 0) id = seen[id];
  return s;
}

PartModel Thigh(const std::string& name) {
  return {name, {0, 1, 2, 3}, {{0, 0, 0}, {60, 30, -150}, {-40, 55, -260}, {10, 20, -380}}, 3.0, {}};
}

BodyModel SharedAndExtraModel() {
  BodyModel m;
  m.marker_names = {"HIP", "T1", "T2", "KNEE", "S1", "S2", "ANK", "EXTRA"};
  m.parts.push_back({"thigh", {0, 1, 2, 3}, {{0, 0, 0}, {60, 30, -150}, {-40, 55, -260}, {10, 0, -420}}, 3.0, {}});
  m.parts.push_back({"shank", {3, 4, 5, 6}, {{0, 0, 0}, {55, -20, -130}, {-35, 60, -240}, {5, 10, -400}}, 3.0, {}});
  return m;
}

BodyModel ThighAndIsoscelesShank(bool with_joint) {
  BodyModel m;
  m.marker_names = {"T1", "T2", "T3", "T4", "SA", "SB", "SC"};
  m.parts.push_back(Thigh());
  m.parts.push_back({"shank", {4, 5, 6}, {{0, 0, -100}, {40, 0, -250}, {-40, 0, -250}}, 3.0, {}});
  LinkModel link{0, 1, {}, {}};
  if (with_joint) link.joints.push_back({Eigen::Vector3d(10, 60, -420), Eigen::Vector3d(0, 60, 0), 10.0});
  m.links.push_back(link);
  return m;
}

RigidTransform KneeBentShank() {
  RigidTransform shank;
  shank.rotation = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()).toRotationMatrix();
  shank.translation = Eigen::Vector3d(10, 60, -420) - shank.rotation * Eigen::Vector3d(0, 60, 0);
  return shank;
}

BodyModel ThighAndIsoscelesShankWithBands(const RigidTransform& shank) {
  BodyModel m = ThighAndIsoscelesShank(false);
  for (int t = 0; t < 4; ++t)
    for (int s = 4; s < 7; ++s) {
      const double d = (m.parts[0].local_mm[t] - shank * m.parts[1].local_mm[s - 4]).norm();
      m.links[0].bands.push_back({t, s, d - 8.0, d + 8.0});
    }
  return m;
}

}  // namespace ptm::label

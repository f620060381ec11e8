// Synthetic labeling scenes shared by the tests and benchmarks: the paper's Table 1 workload
// (six congruent polyhedra plus random markers), its Table 3 case (20 markers on 5 asymmetric
// parts), and a 48-marker articulated full body of our design (the paper's Fig. 6 puts 48
// markers on a 34-DOF body). All positions in mm; every generator is seeded and deterministic.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Dense>

#include "ptm/label/body_model.h"
#include "ptm/label/rigid_fit.h"

namespace ptm::label {

// One unlabeled frame with its ground truth.
struct Scene {
  std::vector<double> xyz;  // n x 3, mm
  std::vector<int> truth;  // per point: marker index, or -1 for a ghost / random marker
  int num_points() const { return static_cast<int>(truth.size()); }
};

// Random asymmetric polyhedron: num_markers vertices in a box of size_mm, every pair of
// inter-vertex distances differing by >= min_gap_mm and every vertex >= 0.3 size_mm apart.
std::vector<Eigen::Vector3d> RandomPolyhedron(int num_markers, double size_mm, double min_gap_mm, std::mt19937_64& rng);

// Uniformly random rotation.
Eigen::Matrix3d RandomRotation(std::mt19937_64& rng);

// Table 1: six parts sharing one random polyhedron of markers_per_part vertices (no links),
// placed at random poses in a 2 m cube, plus num_points - 6 * markers_per_part random points.
struct Table1Case {
  BodyModel model;
  Scene scene;
};
Table1Case MakeTable1Case(int markers_per_part, int num_points, uint64_t seed);

// The Table 3 case: 20 markers on 5 asymmetric tetrahedra linked as a chain (links learned from
// the generator's articulated poses).
// Articulated bodies: parts on a kinematic tree with random joint rotations per frame.
class ArticulatedBody {
 public:
  // 48 markers, 14 parts (head, chest, pelvis, upper arms, forearms, hands, thighs, shanks, feet).
  static ArticulatedBody FullBody48(uint64_t seed);
  // 20 markers, 5 parts (head, chest, pelvis, two thighs).
  static ArticulatedBody Table3(uint64_t seed);

  const BodyModel& model() const { return model_; }
  // Samples a frame: random joint angles (up to max_angle_deg), a random global rigid motion,
  // dropout (probability per marker), ghosts (uniform in the body's bounding box, >= 30 mm from
  // every marker), Gaussian noise (sigma, mm), points shuffled.
  Scene Sample(std::mt19937_64& rng, double dropout, int ghosts, double noise_mm, double max_angle_deg = 35.0) const;
  // Marker positions (world, mm) for a random pose.
  std::vector<Eigen::Vector3d> Pose(std::mt19937_64& rng, double max_angle_deg) const;
  // Marker positions at time t (s) of a smooth motion: every joint swings sinusoidally (10-35
  // deg, 0.5-1.5 Hz), the trunk sways a fifth of that, and the root walks at 1 m/s while
  // turning; for temporal-prior runs.
  std::vector<Eigen::Vector3d> Motion(double t) const;

 private:
  struct Segment {
    int parent = -1;
    Eigen::Vector3d joint_in_parent = Eigen::Vector3d::Zero();
    Eigen::Vector3d swing_axis = Eigen::Vector3d::UnitX();
    double amplitude = 0, frequency = 1, phase = 0;
  };
  void Finish(uint64_t seed);
  BodyModel model_;
  std::vector<Segment> segments_;  // one per part
};

// Scene from world marker positions: applies dropout, ghosts, noise and shuffles.
Scene MakeScene(const std::vector<Eigen::Vector3d>& markers, std::mt19937_64& rng, double dropout, int ghosts,
                double noise_mm);

}  // namespace ptm::label

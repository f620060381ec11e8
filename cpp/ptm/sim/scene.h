// Procedural scenes for benchmarks: random rigid polyhedra moving smoothly, plus distractors.
//
// A scene holds rigid marker sets (given shapes, or random asymmetric ones: no two markers closer
// than min_separation_mm and no two inter-marker distances within min_distance_gap_mm of each
// other, so that the polyhedra search of Kurihara et al. 2002, sec. 3.2, has a unique answer)
// and single distractor markers. Each body moves smoothly: its centre and its rotation vector are
// sums of num_harmonics sinusoids per axis with random frequencies in [min, max]_frequency_hz and
// random phases,
//   centre(t) = c + sum_h a_h sin(2 pi f_h t + phi_h),   sum_h a_h <= 0.9 half-extent of the box
// so the centres never leave the volume; world_from_body(t) = (Rot(rotvec(t)), centre(t)).
// Positions are closed form at any time; every draw comes from the seed.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ptm/geometry/camera.h"
#include "ptm/geometry/rotation.h"
#include "ptm/sim/random.h"

namespace ptm::sim {

struct PolyhedraSceneOptions {
  // Number of random bodies (used when no shapes are given).
  int num_bodies = 8;
  // Markers per random body, drawn uniformly in [min, max].
  int min_markers_per_body = 4;
  int max_markers_per_body = 6;
  // Independently moving single markers.
  int num_distractors = 4;
  // Box the body centres stay in, mm.
  Eigen::Vector3d volume_min_mm = Eigen::Vector3d(-1500, -1500, 200);
  Eigen::Vector3d volume_max_mm = Eigen::Vector3d(1500, 1500, 1800);
  // Extent of a random body (cube side the markers are drawn in), mm.
  double size_mm = 220.0;
  // Smallest distance between two markers of a random body, mm.
  double min_separation_mm = 40.0;
  // Smallest difference between two inter-marker distances of a random body, mm.
  double min_distance_gap_mm = 6.0;
  // Frequency range of the motion harmonics, Hz.
  double min_frequency_hz = 0.1;
  double max_frequency_hz = 0.6;
  // Bound of the rotation vector's components, rad.
  double max_angle_rad = 1.5;
  // Sinusoids per axis.
  int num_harmonics = 3;
  // Seed of every draw.
  uint64_t seed = 0;

  bool Check(std::string* why = nullptr) const;
};

// A random asymmetric polyhedron of n markers centred on its mean (rows, mm), or nullopt when
// none is found in max_tries draws.
std::optional<PointsX3> RandomPolyhedron(Xorshift64Star& rng, int n, double size_mm,
                                         double min_separation_mm, double min_distance_gap_mm,
                                         int max_tries = 10000);

class PolyhedraScene {
 public:
  // Random bodies from the options, or the given body-frame shapes (each >= 1 marker, mm).
  explicit PolyhedraScene(const PolyhedraSceneOptions& options, std::vector<PointsX3> shapes = {});

  int num_bodies() const { return static_cast<int>(shapes_.size()); }
  int num_markers() const { return static_cast<int>(labels_.size()); }
  // "B<i>_M<j>" for body markers, "D<i>" for distractors.
  const std::vector<std::string>& labels() const { return labels_; }
  // Body index of each marker, -1 for distractors.
  const std::vector<int>& body_of_marker() const { return body_of_marker_; }
  const std::vector<PointsX3>& shapes() const { return shapes_; }

  // World positions of every marker at time t (s), (num_markers, 3) mm.
  void Positions(double t_s, PointsX3* points) const;
  Rigidd WorldFromBody(int body, double t_s) const;

 private:
  struct Harmonics {
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();
    std::vector<Eigen::Vector3d> amplitude, frequency_hz, phase;
    Eigen::Vector3d operator()(double t) const;
  };
  Harmonics Draw(Xorshift64Star& rng, const Eigen::Vector3d& offset,
                 const Eigen::Vector3d& bound) const;

  PolyhedraSceneOptions options_;
  std::vector<PointsX3> shapes_;
  std::vector<Harmonics> centre_, rotation_, distractors_;
  std::vector<std::string> labels_;
  std::vector<int> body_of_marker_;
};

}  // namespace ptm::sim

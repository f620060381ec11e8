// Synthetic wand waves for tests and benchmarks: fixed cameras on a ring around the volume, wand
// poses drawn uniformly in the volume with random directions, the true projections plus Gaussian
// centroid noise (no rendering: the image path is tested from Python with the simulator).
#pragma once

#include <cstdint>
#include <vector>

#include "ptm/calib/wand_calibration.h"

namespace ptm {

struct WandScene {
  std::vector<FixedCamera> truth;      // true cameras (with distortion)
  std::vector<FixedCamera> initial;    // nominal intrinsics (alpha off, no distortion), identity poses
  WandModel wand;
  std::vector<WandSighting> sightings;
  PointsX3 floor_model;                // L-frame markers in the world, mm
  std::vector<PointsX2> floor_centroids;  // per camera, shuffled, with noise
};

// `num_cameras` on a 4 m ring, 2.6 m up, aimed at (0, 0, 900) mm; a 5-marker 500 mm wand.
WandScene MakeWandScene(int num_cameras, int num_frames, double noise_px, uint64_t seed);

// A wave of `num_frames` wand poses seen by `cameras` (a sighting needs every marker inside the
// image, 3 px from the border).
std::vector<WandSighting> SimulateWave(const std::vector<FixedCamera>& cameras,
                                       const WandModel& wand, int num_frames, double noise_px,
                                       uint64_t seed);

}  // namespace ptm

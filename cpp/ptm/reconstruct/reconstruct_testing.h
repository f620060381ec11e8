// Test and benchmark helper: a synthetic ring of ceiling pan-tilt cameras aimed at the capture
// volume, random markers, and frames made by projecting the markers with Gaussian pixel noise.
// Header-only; not part of the library's API.
#pragma once

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <vector>

#include "ptm/geometry/camera.h"
#include "ptm/reconstruct/reconstruct.h"

namespace ptm::testing {

// n cameras on a circle of radius 3300 mm at 3000 mm height, each aimed at (0, 0, 1000) mm,
// with mild barrel distortion.
inline std::vector<Camera> MakeRig(int n, std::vector<Eigen::Vector2d>* angles) {
  std::vector<Camera> rig;
  angles->clear();
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n + 0.1;
    const Eigen::Vector3d pos(3300 * std::cos(a), 3300 * std::sin(a), 3000 - 150 * (i % 2));
    PanTiltHead head = PanTiltHead::CeilingMounted(pos, a + M_PI);
    Intrinsics in;
    in.alpha = 600;
    in.k1 = -0.08;
    in.k2 = 0.01;
    in.p1 = 1e-4;
    in.p2 = -2e-4;
    const AimResult aim = AimAt(head, Eigen::Vector3d(0, 0, 1000));
    angles->emplace_back(aim.pan, aim.tilt);
    rig.emplace_back("cam" + std::to_string(i), in, head);
  }
  return rig;
}

// m markers uniform in a 1400 x 1400 x 1800 mm box around (0, 0, 1000), at least 30 mm apart.
inline PointsX3 RandomMarkers(int m, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(-700, 700), uz(100, 1900);
  PointsX3 pts(m, 3);
  for (int i = 0; i < m; ++i) {
    for (int tries = 0; tries < 1000; ++tries) {
      const Eigen::RowVector3d p(ux(rng), ux(rng), uz(rng));
      bool ok = true;
      for (int j = 0; j < i; ++j)
        if ((pts.row(j) - p).norm() < 30) ok = false;
      if (ok || tries == 999) {
        pts.row(i) = p;
        break;
      }
    }
  }
  return pts;
}

// Projects the markers into every camera with noise (px sigma) and shuffles each camera's
// centroids. truth[s][j] = marker index of centroid j of slot s. Each observation is dropped
// with probability `drop` (occlusion).
inline FrameInput MakeFrame(std::vector<Camera>& rig, const std::vector<Eigen::Vector2d>& angles,
                            const PointsX3& markers, double noise_px, uint32_t seed,
                            std::vector<std::vector<int>>* truth, double drop = 0.0) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  std::uniform_real_distribution<double> u01(0, 1);
  FrameInput f;
  f.frame_index = seed;
  truth->assign(rig.size(), {});
  for (size_t c = 0; c < rig.size(); ++c) {
    rig[c].SetAngles(angles[c].x(), angles[c].y());
    PointsX2 px;
    Eigen::Matrix<bool, Eigen::Dynamic, 1> valid, in_image;
    rig[c].Project(markers, &px, &valid, &in_image);
    std::vector<int> idx;
    for (int i = 0; i < markers.rows(); ++i)
      if (valid(i) && in_image(i) && u01(rng) >= drop) idx.push_back(i);
    std::shuffle(idx.begin(), idx.end(), rng);
    CameraFrame cf;
    cf.camera = static_cast<int>(c);
    cf.pan_rad = angles[c].x();
    cf.tilt_rad = angles[c].y();
    cf.centroids_px.resize(static_cast<Eigen::Index>(idx.size()), 2);
    for (size_t j = 0; j < idx.size(); ++j) {
      cf.centroids_px(j, 0) = px(idx[j], 0) + noise(rng);
      cf.centroids_px(j, 1) = px(idx[j], 1) + noise(rng);
    }
    (*truth)[c] = idx;
    f.cameras.push_back(std::move(cf));
  }
  return f;
}

// Oracle tracks: for every marker the (slot, centroid) pairs that see it.
inline std::vector<std::vector<std::pair<int, int>>> TruthTracks(
    const std::vector<std::vector<int>>& truth, int num_markers) {
  std::vector<std::vector<std::pair<int, int>>> tracks(num_markers);
  for (size_t s = 0; s < truth.size(); ++s)
    for (size_t j = 0; j < truth[s].size(); ++j)
      tracks[truth[s][j]].emplace_back(static_cast<int>(s), static_cast<int>(j));
  return tracks;
}

}  // namespace ptm::testing

#include "ptm/calib/wand_simulator.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace ptm {

namespace {

// cam_from_world of a camera at `eye` looking at `target` with the image's y axis down.
Rigidd LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Rigidd world_from_cam;
  world_from_cam.R.col(0) = x;
  world_from_cam.R.col(1) = y;
  world_from_cam.R.col(2) = z;
  world_from_cam.t = eye;
  return world_from_cam.Inverse();
}

bool Inside(const Intrinsics& in, const Eigen::Vector2d& px, double margin) {
  return px.x() >= margin && px.y() >= margin && px.x() <= in.width - 1 - margin &&
         px.y() <= in.height - 1 - margin;
}

}  // namespace

std::vector<WandSighting> SimulateWave(const std::vector<FixedCamera>& cameras,
                                       const WandModel& wand, int num_frames, double noise_px,
                                       uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ux(-1200, 1200), uz(300, 1800);
  std::normal_distribution<double> n01(0.0, 1.0);
  const int K = wand.num_markers();
  std::vector<WandSighting> out;
  for (int f = 0; f < num_frames; ++f) {
    const Eigen::Vector3d c(ux(rng), ux(rng), uz(rng));
    const Eigen::Vector3d d = Eigen::Vector3d(n01(rng), n01(rng), n01(rng)).normalized();
    for (int cam = 0; cam < static_cast<int>(cameras.size()); ++cam) {
      WandSighting s;
      s.frame = f;
      s.camera = cam;
      s.pixels.resize(K, 2);
      bool ok = true;
      for (int k = 0; k < K && ok; ++k) {
        const Eigen::Vector3d X = c + (wand.offsets_mm[k] - 0.5 * wand.length_mm()) * d;
        Eigen::Vector2d px;
        ok = Project(cameras[cam].intrinsics, cameras[cam].cam_from_world * X, &px) &&
             Inside(cameras[cam].intrinsics, px, 3.0);
        s.pixels.row(k) << px.x() + noise_px * n01(rng), px.y() + noise_px * n01(rng);
      }
      if (ok) out.push_back(s);
    }
  }
  return out;
}

WandScene MakeWandScene(int num_cameras, int num_frames, double noise_px, uint64_t seed) {
  WandScene s;
  s.wand.offsets_mm = {0.0, 60.0, 200.0, 300.0, 500.0};
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (int c = 0; c < num_cameras; ++c) {
    const double a = 2.0 * M_PI * c / num_cameras + 0.3 * n01(rng) / num_cameras;
    FixedCamera t;
    t.id = "cam" + std::to_string(c);
    t.intrinsics.alpha = 600.0 + 10.0 * n01(rng);
    t.intrinsics.cx = 255.5 + 3.0 * n01(rng);
    t.intrinsics.cy = 255.5 + 3.0 * n01(rng);
    t.intrinsics.k1 = -0.08 + 0.02 * n01(rng);
    t.intrinsics.k2 = 0.02 * n01(rng);
    t.intrinsics.p1 = 0.001 * n01(rng);
    t.intrinsics.p2 = 0.001 * n01(rng);
    t.cam_from_world = LookAt(Eigen::Vector3d(4000 * std::cos(a), 4000 * std::sin(a), 2600),
                              Eigen::Vector3d(0, 0, 900) + 100.0 * Eigen::Vector3d(n01(rng), n01(rng), 0));
    s.truth.push_back(t);
    FixedCamera i;
    i.id = t.id;
    i.intrinsics = Intrinsics();
    i.intrinsics.alpha = 600.0;
    s.initial.push_back(i);
  }
  s.sightings = SimulateWave(s.truth, s.wand, num_frames, noise_px, seed + 1);
  // L-frame: corner at the origin, 600 mm x arm (two markers), 400 mm y arm.
  s.floor_model.resize(4, 3);
  s.floor_model << 0, 0, 0, 300, 0, 0, 600, 0, 0, 0, 400, 0;
  for (const FixedCamera& c : s.truth) {
    PointsX2 px(0, 2);
    std::vector<Eigen::Vector2d> v;
    for (int m = 0; m < 4; ++m) {
      Eigen::Vector2d p;
      if (Project(c.intrinsics, c.cam_from_world * s.floor_model.row(m).transpose(), &p) &&
          Inside(c.intrinsics, p, 3.0)) {
        v.push_back(p + 0.05 * Eigen::Vector2d(n01(rng), n01(rng)));
      }
    }
    std::shuffle(v.begin(), v.end(), rng);
    px.resize(static_cast<Eigen::Index>(v.size()), 2);
    for (size_t k = 0; k < v.size(); ++k) px.row(static_cast<Eigen::Index>(k)) = v[k].transpose();
    s.floor_centroids.push_back(px);
  }
  return s;
}

}  // namespace ptm

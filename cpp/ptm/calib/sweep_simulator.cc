#include "ptm/calib/sweep_simulator.h"

#include <random>

namespace ptm {

Camera PerturbCamera(const Camera& nominal, const CameraPerturbation& p, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  Intrinsics in = nominal.intrinsics();
  in.alpha *= 1.0 + p.alpha_sigma_fraction * n01(rng);
  in.cx += p.principal_point_sigma_px * n01(rng);
  in.cy += p.principal_point_sigma_px * n01(rng);
  in.k1 = p.k1;
  in.k2 = p.k2;
  in.p1 = p.p1;
  in.p2 = p.p2;
  auto h = nominal.head().ToParams();
  // Layout (pan_tilt_head.h): angles at 0-2, 6, 7, 10, 11, 14-16; lengths at 3-5, 8, 9, 12, 13, 17-19.
  for (int i : {0, 1, 2, 6, 7, 10, 11, 14, 15, 16}) h[i] += p.angle_sigma_rad * n01(rng);
  for (int i : {3, 4, 5, 8, 9, 12, 13, 17, 18, 19}) h[i] += p.length_sigma_mm * n01(rng);
  PanTiltHead head = nominal.head();
  head.SetParams(h.data());
  return Camera(nominal.id(), in, head);
}

CalibrationFrame MakeBoxFrame(int num_markers, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                              uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  CalibrationFrame f;
  f.points_in_world.resize(num_markers, 3);
  for (int m = 0; m < num_markers; ++m) {
    f.marker_ids.push_back(m);
    for (int k = 0; k < 3; ++k) f.points_in_world(m, k) = lo[k] + (hi[k] - lo[k]) * u(rng);
  }
  return f;
}

std::vector<PanTiltObservation> SimulateSweep(const Camera& nominal, const Camera& truth,
                                              const CalibrationFrame& frame,
                                              const SweepOptions& o, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, o.noise_px);
  // Mis-associations draw from their own stream so that a clean and a dirty sweep with the same
  // seed share orientations and noise.
  std::mt19937_64 rng_bad(seed ^ 0x9e3779b97f4a7c15ULL);
  std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.0, 1.0);
  const Eigen::Vector3d centroid = frame.points_in_world.colwise().mean().transpose();
  const AimResult aim = AimAt(nominal.head(), centroid);
  const double reach = o.offset_fraction_of_fov * nominal.intrinsics().HorizontalFovRad();
  std::vector<PanTiltObservation> out;
  Camera cam = truth;
  for (int k = 0; k < o.num_orientations; ++k) {
    const double pan = aim.pan + (o.tilt_only ? 0.0 : reach * u(rng));
    const double tilt = aim.tilt + (o.pan_only ? 0.0 : reach * u(rng));
    cam.SetAngles(pan, tilt);
    PointsX2 px;
    Eigen::Matrix<bool, Eigen::Dynamic, 1> valid, in_image;
    cam.Project(frame.points_in_world, &px, &valid, &in_image);
    for (int m = 0; m < frame.num_markers(); ++m) {
      if (!valid[m] || !in_image[m]) continue;
      PanTiltObservation ob;
      ob.pan_rad = pan;
      ob.tilt_rad = tilt;
      ob.timestamp_ns = static_cast<int64_t>(k) * 1000000000LL;
      ob.marker_id = frame.marker_ids[m];
      ob.pixel = px.row(m).transpose() + Eigen::Vector2d(noise(rng), noise(rng));
      if (o.mis_association_fraction > 0 && u01(rng_bad) < o.mis_association_fraction) {
        int other = m;
        while (other == m && frame.num_markers() > 1)
          other = static_cast<int>(u01(rng_bad) * frame.num_markers()) % frame.num_markers();
        ob.marker_id = frame.marker_ids[other];
      }
      out.push_back(ob);
    }
  }
  return out;
}

double PointingErrorMm(const Camera& estimate, const Camera& truth, double pan, double tilt,
                       double distance_mm) {
  const Rigidd we = estimate.head().WorldFromCam(pan, tilt);
  const Rigidd wt = truth.head().WorldFromCam(pan, tilt);
  // The pixel the model calls its optical axis (its principal point), and where the true camera's
  // ray through that pixel is at distance_mm.
  Eigen::Vector3d ray_in_cam;
  const Eigen::Vector2d pp(estimate.intrinsics().cx, estimate.intrinsics().cy);
  if (!Unproject(truth.intrinsics(), pp, &ray_in_cam)) return NAN;
  const Eigen::Vector3d target = wt.t + distance_mm * (wt.R * ray_in_cam);
  const Eigen::Vector3d axis = we.R.col(2);
  const Eigen::Vector3d v = target - we.t;
  return (v - v.dot(axis) * axis).norm();
}

double OpticalAxisErrorMm(const Camera& estimate, const Camera& truth, double pan, double tilt,
                          double distance_mm) {
  const Rigidd we = estimate.head().WorldFromCam(pan, tilt);
  const Rigidd wt = truth.head().WorldFromCam(pan, tilt);
  const Eigen::Vector3d target = wt.t + distance_mm * wt.R.col(2);
  const Eigen::Vector3d axis = we.R.col(2);
  const Eigen::Vector3d v = target - we.t;
  return (v - v.dot(axis) * axis).norm();
}

double CentreErrorMm(const Camera& estimate, const Camera& truth, double pan, double tilt) {
  return (estimate.head().WorldFromCam(pan, tilt).t - truth.head().WorldFromCam(pan, tilt).t).norm();
}

}  // namespace ptm

#include "ptm/sim/studio.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ptm::sim {

bool SimStudioOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = "SimStudioOptions." + m;
    return false;
  };
  auto s = [](double v) { return std::to_string(v); };
  if (!(frame_rate_hz > 0.0 && frame_rate_hz <= 100000.0))
    return fail("frame_rate_hz must be in (0, 1e5], got " + s(frame_rate_hz));
  if (!(exposure_us > 0.0 && exposure_us * 1e-6 * frame_rate_hz <= 1.0))
    return fail("exposure_us must be in (0, frame period], got " + s(exposure_us));
  if (!(marker_diameter_mm > 0.0))
    return fail("marker_diameter_mm must be > 0, got " + s(marker_diameter_mm));
  if (!(peak_dn_at_reference > 0.0))
    return fail("peak_dn_at_reference must be > 0, got " + s(peak_dn_at_reference));
  if (!(reference_distance_mm > 0.0))
    return fail("reference_distance_mm must be > 0, got " + s(reference_distance_mm));
  if (!(near_mm > 0.0)) return fail("near_mm must be > 0, got " + s(near_mm));
  if (!(encoder_rate_hz >= 0.0 && encoder_rate_hz <= 1e6))
    return fail("encoder_rate_hz must be in [0, 1e6], got " + s(encoder_rate_hz));
  if (!(random_ghosts_per_frame >= 0.0 && random_ghosts_per_frame <= 100.0))
    return fail("random_ghosts_per_frame must be in [0, 100], got " + s(random_ghosts_per_frame));
  if (!(ghost_radius_px > 0.0))
    return fail("ghost_radius_px must be > 0, got " + s(ghost_radius_px));
  if (!(ghost_peak_dn >= 0.0)) return fail("ghost_peak_dn must be >= 0, got " + s(ghost_peak_dn));
  for (size_t i = 0; i < fixed_ghosts.size(); ++i) {
    const FixedGhost& g = fixed_ghosts[i];
    if (!(g.radius_px > 0.0 && std::isfinite(g.u) && std::isfinite(g.v) && g.peak_dn >= 0.0))
      return fail("fixed_ghosts[" + std::to_string(i) +
                  "] needs finite u, v, radius_px > 0, peak_dn >= 0");
  }
  std::string w;
  if (!render.Check(&w)) return fail("render: " + w);
  return true;
}

SimStudio::SimStudio(std::vector<Camera> cameras, std::vector<MotorPair> motors,
                     std::vector<Eigen::Vector2d> home, SimStudioOptions options,
                     std::vector<Capsule> capsules)
    : cameras_(std::move(cameras)), options_(std::move(options)), capsules_(std::move(capsules)) {
  std::string why;
  if (!options_.Check(&why)) throw std::invalid_argument("SimStudio: " + why);
  const size_t n = cameras_.size();
  if (n == 0) throw std::invalid_argument("SimStudio: no cameras");
  if (motors.size() != n || home.size() != n)
    throw std::invalid_argument("SimStudio: " + std::to_string(n) + " cameras but " +
                                std::to_string(motors.size()) + " motor pairs and " +
                                std::to_string(home.size()) + " home poses");
  for (size_t i = 0; i < capsules_.size(); ++i) {
    const Capsule& c = capsules_[i];
    if (c.end_a.empty() || c.end_b.empty() || !(c.radius_mm > 0.0))
      throw std::invalid_argument("SimStudio: capsule " + std::to_string(i) +
                                  " needs markers at both ends and radius_mm > 0");
  }
  for (size_t c = 0; c < n; ++c) {
    const Intrinsics& in = cameras_[c].intrinsics();
    if (!in.IsValid(&why))
      throw std::invalid_argument("SimStudio: camera " + cameras_[c].id() + ": " + why);
    for (const MotorAxisOptions* m : {&motors[c].pan, &motors[c].tilt}) {
      if (!m->Check(&why))
        throw std::invalid_argument("SimStudio: camera " + cameras_[c].id() + " motor: " + why);
    }
    units_.emplace_back(motors[c].pan, motors[c].tilt, home[c].x(), home[c].y());
    renderers_.emplace_back(in.width, in.height, options_.render, StreamSeed(options_.seed, c + 1));
    // Valid field: 1.2 x the normalised radius of the farthest image corner, shrunk until the
    // radial distortion is monotonic (beyond it, far off-axis points would fold into the image).
    double r2 = 0.0;
    for (const Eigen::Vector2d& corner :
         {Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(in.width - 0.5, -0.5),
          Eigen::Vector2d(-0.5, in.height - 0.5),
          Eigen::Vector2d(in.width - 0.5, in.height - 0.5)}) {
      Eigen::Vector3d ray;
      if (Unproject(in, corner, &ray) && ray.z() > 0.0)
        r2 = std::max(r2, (ray.x() * ray.x() + ray.y() * ray.y()) / (ray.z() * ray.z()));
    }
    double r = 1.2 * std::sqrt(r2 > 0.0 ? r2 : 1.0);
    while (r > 1e-3 && 1.0 + 3.0 * in.k1 * r * r + 5.0 * in.k2 * r * r * r * r <= 0.05) r *= 0.97;
    max_normalized_r2_.push_back(r * r);
  }
  encoder_period_ns_ = options_.encoder_rate_hz > 0.0
                           ? std::max<int64_t>(1, std::llround(1e9 / options_.encoder_rate_hz))
                           : 0;
}

int64_t SimStudio::FrameTimestampNs(int64_t frame_index) const {
  return std::llround(static_cast<double>(frame_index) * 1e9 / options_.frame_rate_hz);
}

size_t SimStudio::FrameBytes() const {
  size_t n = 0;
  for (const Camera& c : cameras_)
    n += static_cast<size_t>(c.intrinsics().width) * c.intrinsics().height;
  return n;
}

void SimStudio::SetTarget(int c, double pan_rad, double tilt_rad) {
  if (c < 0 || c >= num_cameras())
    throw std::invalid_argument("SimStudio::SetTarget: camera index " + std::to_string(c) +
                                " out of range [0, " + std::to_string(num_cameras()) + ")");
  units_[c].SetTarget(pan_rad, tilt_rad);
}

void SimStudio::AdvanceAll(int64_t t_ns, std::vector<EncoderSample>* log) {
  if (t_ns < now_ns_) return;
  if (encoder_period_ns_ > 0) {
    while (next_encoder_ns_ <= t_ns) {
      for (size_t c = 0; c < units_.size(); ++c) {
        units_[c].AdvanceTo(next_encoder_ns_);
        if (log) {
          const PanTiltReading r = units_[c].ReadEncoders();
          log->push_back({static_cast<int>(c), next_encoder_ns_, r.pan.counts, r.tilt.counts,
                          r.pan.angle_rad, r.tilt.angle_rad});
        }
      }
      next_encoder_ns_ += encoder_period_ns_;
    }
  }
  for (PanTiltUnit& u : units_) u.AdvanceTo(t_ns);
  now_ns_ = t_ns;
}

namespace {

// Pixel of a camera-frame point with the 7 intrinsic parameters; false behind the camera.
inline bool ProjectWith(const std::array<double, 7>& ip, const Eigen::Vector3d& pc,
                        Eigen::Vector2d* px) {
  return ProjectCamPoint(ip.data(), pc.data(), px->data());
}

// Poisson-distributed count (Knuth), fine for small means.
int Poisson(Xorshift64Star& rng, double mean) {
  if (mean <= 0.0) return 0;
  const double l = std::exp(-mean);
  int k = 0;
  double p = rng.Uniform();
  while (p > l && k < 1000) {
    ++k;
    p *= rng.Uniform();
  }
  return k;
}

}  // namespace

void SimStudio::RenderFrame(int64_t frame_index, const PointsX3& points,
                            const PointsX3* points_open, const PointsX3* points_close,
                            std::vector<uint8_t>* images, FrameTruth* truth,
                            std::vector<EncoderSample>* encoder_log) {
  if (frame_index <= last_frame_)
    throw std::invalid_argument("SimStudio::RenderFrame: frame " + std::to_string(frame_index) +
                                " after frame " + std::to_string(last_frame_) +
                                ": frames must increase (the motors only run forward)");
  const Eigen::Index m = points.rows();
  for (const PointsX3* p : {points_open, points_close}) {
    if (p && p->rows() != m)
      throw std::invalid_argument("SimStudio::RenderFrame: exposure points have " +
                                  std::to_string(p->rows()) + " rows, points have " +
                                  std::to_string(m));
  }
  last_frame_ = frame_index;
  const int64_t t_k = FrameTimestampNs(frame_index);
  const int64_t half_ns = std::llround(options_.exposure_us * 500.0);
  const bool blur = options_.render.motion_blur_samples > 1;
  const int nc = num_cameras();

  std::vector<Eigen::Vector2d> open_angles(nc);
  if (blur) AdvanceAll(t_k - half_ns, encoder_log);
  for (int c = 0; c < nc; ++c)
    open_angles[c] = {units_[c].pan().angle_rad(), units_[c].tilt().angle_rad()};
  AdvanceAll(t_k, encoder_log);

  truth->frame_index = frame_index;
  truth->timestamp_ns = t_k;
  truth->points = points;
  truth->cameras.resize(nc);
  images->resize(FrameBytes());
  const std::vector<PlacedCapsule> placed = PlaceCapsules(capsules_, points);
  const double radius_mm = 0.5 * options_.marker_diameter_mm;
  std::vector<double> depth(m);

  size_t offset = 0;
  for (int c = 0; c < nc; ++c) {
    Camera& cam = cameras_[c];
    const Intrinsics& in = cam.intrinsics();
    const auto ip = in.ToParams();
    CameraTruth& ct = truth->cameras[c];
    ct.pan_rad = units_[c].pan().angle_rad();
    ct.tilt_rad = units_[c].tilt().angle_rad();
    ct.pan_encoder = units_[c].pan().ReadEncoder();
    ct.tilt_encoder = units_[c].tilt().ReadEncoder();
    cam.SetAngles(ct.pan_rad, ct.tilt_rad);
    ct.cam_from_world = cam.cam_from_world();
    const Eigen::Vector3d eye = cam.Center();
    ct.pixels.setConstant(m, 2, NAN);
    ct.radius_px.setConstant(m, NAN);
    ct.flags.assign(m, 0);
    ct.ghosts.clear();

    for (Eigen::Index i = 0; i < m; ++i) {
      const Eigen::Vector3d p = points.row(i).transpose();
      if (!p.allFinite()) {
        ct.flags[i] = kMissing;
        continue;
      }
      const Eigen::Vector3d pc = ct.cam_from_world * p;
      depth[i] = pc.norm();
      Eigen::Vector2d px;
      if (!ProjectWith(ip, pc, &px)) continue;
      uint8_t f = kInFront;
      ct.pixels.row(i) = px.transpose();
      // Image radius: half the distance between the images of the sphere's two limb points
      // across the line of sight (includes the local distortion scale).
      Eigen::Vector3d e = pc.cross(Eigen::Vector3d::UnitY());
      if (e.squaredNorm() < 1e-12 * pc.squaredNorm()) e = pc.cross(Eigen::Vector3d::UnitX());
      e.normalize();
      Eigen::Vector2d pa, pb;
      if (ProjectWith(ip, pc + radius_mm * e, &pa) && ProjectWith(ip, pc - radius_mm * e, &pb))
        ct.radius_px[i] = 0.5 * (pa - pb).norm();
      const double rn2 = (pc.x() * pc.x() + pc.y() * pc.y()) / (pc.z() * pc.z());
      if (pc.z() >= options_.near_mm && rn2 <= max_normalized_r2_[c] && in.InImage(px))
        f |= kInView;
      ct.flags[i] = f;
    }
    // Occlusion of the markers in view.
    for (Eigen::Index i = 0; i < m; ++i) {
      if (!(ct.flags[i] & kInView)) continue;
      const Eigen::Vector3d p = points.row(i).transpose();
      for (const PlacedCapsule& cap : placed) {
        if (CapsuleHides(cap, eye, p, static_cast<int>(i))) {
          ct.flags[i] |= kOccludedByBody;
          break;
        }
      }
      if (options_.marker_occlusion) {
        const Eigen::Vector2d pi = ct.pixels.row(i).transpose();
        for (Eigen::Index j = 0; j < m; ++j) {
          if (j == i || !(ct.flags[j] & kInFront) || !(depth[j] < depth[i])) continue;
          const double rj = ct.radius_px[j];
          if (!(rj > 0.0)) continue;
          if ((ct.pixels.row(j).transpose() - pi).squaredNorm() < rj * rj) {
            ct.flags[i] |= kOccludedByMarker;
            break;
          }
        }
      }
      if (!(ct.flags[i] & (kOccludedByBody | kOccludedByMarker))) ct.flags[i] |= kDrawn;
    }
    // Disks to draw.
    disks_.clear();
    Rigidd open_from_world, close_from_world;
    if (blur) {
      open_from_world = cam.head().CamFromWorld(open_angles[c].x(), open_angles[c].y());
      close_from_world = cam.head().CamFromWorld(2.0 * ct.pan_rad - open_angles[c].x(),
                                                 2.0 * ct.tilt_rad - open_angles[c].y());
    }
    for (Eigen::Index i = 0; i < m; ++i) {
      if (!(ct.flags[i] & kDrawn)) continue;
      Disk d;
      d.u0 = d.u1 = ct.pixels(i, 0);
      d.v0 = d.v1 = ct.pixels(i, 1);
      d.radius_px = ct.radius_px[i];
      d.depth_mm = depth[i];
      d.peak_dn = options_.peak_dn_at_reference * (options_.reference_distance_mm / depth[i]) *
                  (options_.reference_distance_mm / depth[i]);
      if (blur) {
        const Eigen::Vector3d po = (points_open ? points_open->row(i) : points.row(i)).transpose();
        const Eigen::Vector3d pcl =
            (points_close ? points_close->row(i) : points.row(i)).transpose();
        Eigen::Vector2d a, b;
        if (po.allFinite() && pcl.allFinite() && ProjectWith(ip, open_from_world * po, &a) &&
            ProjectWith(ip, close_from_world * pcl, &b)) {
          d.u0 = a.x();
          d.v0 = a.y();
          d.u1 = b.x();
          d.v1 = b.y();
        }
      }
      disks_.push_back(d);
    }
    // Ghost reflections (behind every marker: depth +inf).
    for (const FixedGhost& g : options_.fixed_ghosts) {
      if (g.camera != -1 && g.camera != c) continue;
      Disk d;
      d.u0 = d.u1 = g.u;
      d.v0 = d.v1 = g.v;
      d.radius_px = g.radius_px;
      d.peak_dn = g.peak_dn;
      d.depth_mm = INFINITY;
      ct.ghosts.push_back(d);
    }
    if (options_.random_ghosts_per_frame > 0.0) {
      Xorshift64Star rng(StreamSeed(options_.seed, 0x67000 + c, frame_index));
      const int n = Poisson(rng, options_.random_ghosts_per_frame);
      for (int g = 0; g < n; ++g) {
        Disk d;
        d.u0 = d.u1 = rng.Uniform() * in.width - 0.5;
        d.v0 = d.v1 = rng.Uniform() * in.height - 0.5;
        d.radius_px = options_.ghost_radius_px * (0.5 + rng.Uniform());
        d.peak_dn = options_.ghost_peak_dn * (0.5 + rng.Uniform());
        d.depth_mm = INFINITY;
        ct.ghosts.push_back(d);
      }
    }
    disks_.insert(disks_.end(), ct.ghosts.begin(), ct.ghosts.end());
    renderers_[c].Render(disks_, StreamSeed(options_.seed, c + 1, frame_index + 1),
                         images->data() + offset);
    offset += static_cast<size_t>(in.width) * in.height;
  }
}

}  // namespace ptm::sim

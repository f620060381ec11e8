// The simulated studio: genlocked pan-tilt cameras (true geometry), their motors, and the
// renderer, producing 8-bit images and the ground truth of every frame.
//
// Timing: frame k's mid-exposure time is t_k = k / frame_rate_hz (ns, rounded). RenderFrame(k)
// advances every motor to t_k (logging encoder samples on the way), then renders each camera with
// the head's true (unquantised) angles at t_k. With motion blur, the exposure runs from
// t_k - e/2 to t_k + e/2: the angles at the opening are the true ones (the motors pass through
// that time), those at the closing are extrapolated linearly through t_k (the future command is
// unknown), and the markers' positions at both ends are given by the caller.
//
// Per camera and marker the truth holds the true projection of the marker centre with the true
// camera (geometry core, distortion included), its flags (MarkerFlag), and its image radius; a
// marker is drawn iff it is present, in view (in front, within the lens's valid field, centre
// inside the image) and neither occluded by the body (capsules) nor by a nearer marker.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "ptm/geometry/camera.h"
#include "ptm/sim/motor.h"
#include "ptm/sim/occlusion.h"
#include "ptm/sim/render.h"

namespace ptm::sim {

// Bits of the per-camera, per-marker truth flags.
enum MarkerFlag : uint8_t {
  kMissing = 1,            // no position in this frame (a gap in the take): never drawn
  kInFront = 2,            // in front of the camera
  kInView = 4,             // in front, in the lens's valid field, centre inside the image
  kOccludedByBody = 8,     // in view but behind a capsule
  kOccludedByMarker = 16,  // in view but behind a nearer marker
  kDrawn = 32,             // rendered into the image
};

// A ghost reflection at a fixed image position.
struct FixedGhost {
  int camera = -1;          // camera index, -1 = every camera
  double u = 0.0, v = 0.0;  // px
  double radius_px = 2.0;
  double peak_dn = 150.0;
};

struct SimStudioOptions {
  // Genlocked frame rate, Hz.
  double frame_rate_hz = 262.0;
  // Exposure time, us (used for motion blur).
  double exposure_us = 1000.0;
  // Marker sphere diameter, mm.
  double marker_diameter_mm = 14.0;
  // Peak signal (above dark) of a marker at reference_distance_mm, DN; falls as 1/distance^2
  // (LED ring light on a retro-reflector: irradiance on the sensor ~ 1/d^2), clipped at 255.
  double peak_dn_at_reference = 400.0;
  // Distance at which a marker's peak signal is peak_dn_at_reference, mm.
  double reference_distance_mm = 3000.0;
  // Nearest distance along the optical axis at which a marker is in view, mm.
  double near_mm = 100.0;
  // Hide markers behind nearer markers.
  bool marker_occlusion = true;
  // Encoder log sample rate per head, Hz (0 = no log).
  double encoder_rate_hz = 1000.0;
  // Mean number of random ghost reflections per camera per frame (Poisson).
  double random_ghosts_per_frame = 0.0;
  // Radius of a random ghost, px (each drawn uniformly in [0.5, 1.5] x this).
  double ghost_radius_px = 1.5;
  // Peak of a random ghost, DN (each drawn uniformly in [0.5, 1.5] x this).
  double ghost_peak_dn = 120.0;
  // Ghosts at fixed image positions.
  std::vector<FixedGhost> fixed_ghosts;
  // Renderer settings (noise, soft edge, blur samples, hot pixels).
  RenderOptions render;
  // Seed of every random stream (noise, hot pixels, ghosts).
  uint64_t seed = 1;

  bool Check(std::string* why = nullptr) const;
};

// Ground truth of one camera in one frame.
struct CameraTruth {
  double pan_rad = 0.0, tilt_rad = 0.0;      // true joint angles at t_k
  EncoderReading pan_encoder, tilt_encoder;  // encoders latched at t_k (genlock)
  Rigidd cam_from_world;                     // true camera pose at t_k
  PointsX2 pixels;                           // (M, 2) true projections, NaN behind the camera
  Eigen::VectorXd radius_px;                 // (M) image radius of each marker, NaN if not in front
  std::vector<uint8_t> flags;                // (M) MarkerFlag bits
  std::vector<Disk> ghosts;                  // ghost reflections drawn in this frame
};

struct FrameTruth {
  int64_t frame_index = 0;
  int64_t timestamp_ns = 0;  // mid-exposure
  PointsX3 points;           // (M, 3) true marker positions, mm, NaN = missing
  std::vector<CameraTruth> cameras;
};

// One encoder log entry of one head.
struct EncoderSample {
  int camera = 0;
  int64_t timestamp_ns = 0;
  int64_t pan_counts = 0, tilt_counts = 0;
  double pan_rad = 0.0, tilt_rad = 0.0;  // counts converted to angles
};

struct MotorPair {
  MotorAxisOptions pan;
  MotorAxisOptions tilt;
};

class SimStudio {
 public:
  // `cameras` are the true cameras; each head starts at rest at `home` (pan, tilt, rad).
  SimStudio(std::vector<Camera> cameras, std::vector<MotorPair> motors,
            std::vector<Eigen::Vector2d> home, SimStudioOptions options,
            std::vector<Capsule> capsules = {});

  int num_cameras() const { return static_cast<int>(cameras_.size()); }
  const Camera& camera(int c) const { return cameras_.at(c); }
  const SimStudioOptions& options() const { return options_; }
  const std::vector<Capsule>& capsules() const { return capsules_; }
  PanTiltUnit& unit(int c) { return units_.at(c); }
  int64_t FrameTimestampNs(int64_t frame_index) const;
  int64_t now_ns() const { return now_ns_; }

  // Commands head c to (pan, tilt) rad (clamped to its soft limits).
  void SetTarget(int c, double pan_rad, double tilt_rad);

  // Advances the motors to t_k and renders frame k. `images` receives num_cameras() row-major
  // images back to back (each width x height of its camera; sized here). `points_open` and
  // `points_close` are the marker positions at the exposure's opening and closing (used when
  // render.motion_blur_samples > 1; nullptr = no marker motion). Frame indices must increase.
  // Encoder samples logged while advancing are appended to `encoder_log` (may be nullptr).
  void RenderFrame(int64_t frame_index, const PointsX3& points, const PointsX3* points_open,
                   const PointsX3* points_close, std::vector<uint8_t>* images, FrameTruth* truth,
                   std::vector<EncoderSample>* encoder_log);

  // Hot pixels of camera c (row-major indices, fixed by the seed).
  const std::vector<int32_t>& hot_pixels(int c) const { return renderers_.at(c).hot_pixels(); }

  // Size in bytes of one frame's images.
  size_t FrameBytes() const;

 private:
  void AdvanceAll(int64_t t_ns, std::vector<EncoderSample>* log);

  std::vector<Camera> cameras_;
  std::vector<PanTiltUnit> units_;
  SimStudioOptions options_;
  std::vector<Capsule> capsules_;
  std::vector<ImageRenderer> renderers_;
  std::vector<double> max_normalized_r2_;  // valid field of each lens
  int64_t now_ns_ = 0;
  int64_t next_encoder_ns_ = 0;
  int64_t encoder_period_ns_ = 0;
  int64_t last_frame_ = -1;
  std::vector<Disk> disks_;  // scratch
};

}  // namespace ptm::sim

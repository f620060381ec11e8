// The tracking controller: aims every pan-tilt camera so that the subject stays seen by as many
// cameras as possible (Kurihara et al. 2002, sec. 2: pan-tilt tracking widens the capture area
// 2.364 times over the same cameras fixed).
//
// Once per frame, from the reconstructed markers (N x 3, mm, world frame; NaN rows = missing):
//  1. Target. The centroid c_k of the finite markers (or, for a camera with an assigned region,
//     of that region's markers plus its offset), and its velocity by an exponential filter of
//     the finite differences, v_k = (1 - s) v_{k-1} + s (c_k - c_{k-1}) / dt. The target is the
//     constant-velocity prediction over the measured latency L (exposure -> motor command):
//     p = c_k + v_k L.
//  2. Inverse pointing through the calibrated DH chain, ptm::AimAt(head, p), nearest the current
//     command; a target outside the joint limits is pointed at as nearly as the limits allow
//     (the unconstrained solution clamped).
//  3. Dead-band: a new goal that differs from the current goal by less than deadband_rad on
//     both axes is ignored, so the heads stand still when the subject does (marker noise and
//     sway do not make them jitter).
//  4. Velocity and acceleration limits: each axis follows its goal with a time-optimal profile
//     (|q'| <= v_max, |q''| <= a_max, braking at a_max so that it arrives without overshoot).
//  5. Lost: with fewer than min_markers markers, the heads hold the last command for
//     lost_hold_s, then run a search pattern: the target sweeps a Lissajous figure over the
//     search rectangle at search_height_mm (each camera at a different phase) until the subject
//     is found again.
//  6. Availability: a head that cannot follow (its drive disabled, in alarm or not following:
//     HeadLink::Drive) is set unavailable by the caller; it gets no new command (its entry is
//     marked available = false and keeps the last one; the caller sends it nothing) and does
//     not count as covering the subject. Made available again, its profile restarts at rest from
//     its measured angle (the head may have been moved meanwhile).
// Every update logs, per camera, the commanded angles and the measured ones (when given) with
// the frame timestamp.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ptm/geometry/camera.h"
#include "ptm/geometry/pan_tilt_head.h"

namespace ptm::hw {

struct TrackingOptions {
  // Latency from a frame's exposure to the motors receiving its command, s (prediction horizon).
  double latency_s = 0.015;
  // Smoothing weight of a new velocity estimate, in (0, 1].
  double velocity_smoothing = 0.3;
  // Predicted subject speeds above this are clamped, mm/s (guards against a mislabel's jump).
  double max_speed_mm_s = 4000.0;
  // Axis velocity limit of the commands, rad/s.
  double max_velocity_rad_s = 6.0;
  // Axis acceleration limit of the commands, rad/s^2.
  double max_acceleration_rad_s2 = 150.0;
  // Goal changes below this on both axes are ignored, rad.
  double deadband_rad = 0.005;
  // Fewest finite markers that count as the subject seen.
  int min_markers = 3;
  // Time the heads hold after the subject is lost before searching, s.
  double lost_hold_s = 0.5;
  // Period of the search figure, s.
  double search_period_s = 6.0;
  // Search rectangle on the floor (x, y), mm, and the height of the search target, mm.
  Eigen::Vector2d search_min_mm = Eigen::Vector2d(-2500.0, -2500.0);
  Eigen::Vector2d search_max_mm = Eigen::Vector2d(2500.0, 2500.0);
  double search_height_mm = 1000.0;
  // Log entries kept (oldest dropped); 0 = no log.
  int log_capacity = 1 << 20;

  bool Check(std::string* why = nullptr) const;
};

enum class TrackMode { kTracking, kHolding, kSearching };
const char* TrackModeName(TrackMode mode);

// A camera's assigned region of the body: the centroid of these marker indices plus an offset.
struct AimRegion {
  std::vector<int> marker_indices;  // empty = every marker
  Eigen::Vector3d offset_mm = Eigen::Vector3d::Zero();
};

struct HeadCommand {
  double pan_rad = 0.0, tilt_rad = 0.0;  // the command for this frame
  double goal_pan_rad = 0.0, goal_tilt_rad = 0.0;  // where the profile is heading
  Eigen::Vector3d target_in_world = Eigen::Vector3d::Zero();  // mm
  bool reachable = true;  // the target is reachable within the joint limits
  TrackMode mode = TrackMode::kHolding;
  bool available = true;  // false: the head cannot follow; send it nothing (pan/tilt are stale)
};

struct TrackingLogEntry {
  int64_t timestamp_ns = 0;
  int camera = 0;
  TrackMode mode = TrackMode::kHolding;
  double commanded_pan_rad = 0.0, commanded_tilt_rad = 0.0;
  bool has_measured = false;
  double measured_pan_rad = NAN, measured_tilt_rad = NAN;
  bool available = true;
};

class TrackingController {
 public:
  // `heads` the calibrated heads; `start` their angles at start (pan, tilt) rad.
  TrackingController(std::vector<PanTiltHead> heads, std::vector<Eigen::Vector2d> start,
                     TrackingOptions options = {});  // throws std::invalid_argument

  int num_cameras() const { return static_cast<int>(heads_.size()); }
  const TrackingOptions& options() const { return options_; }
  void SetLatency(double latency_s);
  void SetRegion(int camera, AimRegion region);
  // Whether head `camera` can follow commands (see 6. above); all are available at start.
  // Throws std::invalid_argument on a bad index.
  void SetAvailable(int camera, bool available);
  bool available(int camera) const;
  // Cameras of the last update aiming at the subject: available, tracking, target reachable.
  int num_covering() const;

  // One frame. `measured` (optional; empty or one per camera) are the heads' measured angles at
  // this frame, NaN = unknown; they are logged, and a camera whose pose is unknown keeps its
  // profile (the command is what the driver will get when it returns).
  const std::vector<HeadCommand>& Update(const Eigen::Ref<const PointsX3>& markers,
                                         int64_t timestamp_ns,
                                         const std::vector<Eigen::Vector2d>& measured = {});

  const std::vector<HeadCommand>& commands() const { return commands_; }
  TrackMode mode() const { return mode_; }
  // The predicted target of the last update (the whole-body centroid), mm; NaN if none.
  const Eigen::Vector3d& predicted_target() const { return predicted_; }
  const std::vector<TrackingLogEntry>& log() const { return log_; }
  void ClearLog() { log_.clear(); }

 private:
  struct AxisProfile {
    double q = 0.0, v = 0.0;
  };
  bool Centroid(const Eigen::Ref<const PointsX3>& markers, const AimRegion* region,
                Eigen::Vector3d* c) const;
  void Aim(int camera, const Eigen::Vector3d& target, HeadCommand* cmd);
  static void Follow(AxisProfile* p, double goal, double dt, double v_max, double a_max);

  std::vector<PanTiltHead> heads_;
  std::vector<PanTiltHead> unlimited_heads_;  // same chain, joint limits opened (for clamping)
  TrackingOptions options_;
  std::vector<std::optional<AimRegion>> regions_;
  std::vector<bool> available_, resume_;  // resume_: made available since the last update
  std::vector<HeadCommand> commands_;
  std::vector<AxisProfile> pan_, tilt_;
  TrackMode mode_ = TrackMode::kHolding;
  bool has_last_ = false;
  int64_t last_ns_ = 0;
  int64_t lost_since_ns_ = 0;
  bool ever_seen_ = false;
  Eigen::Vector3d last_centroid_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d predicted_;
  std::vector<TrackingLogEntry> log_;
};

}  // namespace ptm::hw

#include "ptm/hw/tracking.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ptm::hw {

const char* TrackModeName(TrackMode mode) {
  switch (mode) {
    case TrackMode::kTracking: return "tracking";
    case TrackMode::kHolding: return "holding";
    case TrackMode::kSearching: return "searching";
  }
  return "?";
}

bool TrackingOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(latency_s >= 0 && latency_s < 1.0)) return fail("latency_s: must be in [0, 1)");
  if (!(velocity_smoothing > 0 && velocity_smoothing <= 1)) return fail("velocity_smoothing: must be in (0, 1]");
  if (!(max_speed_mm_s > 0)) return fail("max_speed_mm_s: must be > 0");
  if (!(max_velocity_rad_s > 0)) return fail("max_velocity_rad_s: must be > 0");
  if (!(max_acceleration_rad_s2 > 0)) return fail("max_acceleration_rad_s2: must be > 0");
  if (!(deadband_rad >= 0)) return fail("deadband_rad: must be >= 0");
  if (min_markers < 1) return fail("min_markers: must be >= 1");
  if (!(lost_hold_s >= 0)) return fail("lost_hold_s: must be >= 0");
  if (!(search_period_s > 0)) return fail("search_period_s: must be > 0");
  if (!(search_min_mm.array() < search_max_mm.array()).all()) {
    return fail("search_min_mm: must be < search_max_mm on both axes");
  }
  if (log_capacity < 0) return fail("log_capacity: must be >= 0");
  return true;
}

TrackingController::TrackingController(std::vector<PanTiltHead> heads,
                                       std::vector<Eigen::Vector2d> start, TrackingOptions options)
    : heads_(std::move(heads)), options_(options) {
  std::string why;
  if (!options_.Check(&why)) throw std::invalid_argument("TrackingController: " + why);
  if (heads_.empty()) throw std::invalid_argument("TrackingController: no heads");
  if (start.size() != heads_.size()) {
    throw std::invalid_argument("TrackingController: " + std::to_string(start.size()) +
                                " start angles for " + std::to_string(heads_.size()) + " heads");
  }
  const int n = num_cameras();
  regions_.resize(n);
  available_.assign(n, true);
  resume_.assign(n, false);
  commands_.resize(n);
  pan_.resize(n);
  tilt_.resize(n);
  for (int c = 0; c < n; ++c) {
    if (!heads_[c].IsValid(&why)) {
      throw std::invalid_argument("TrackingController: head " + std::to_string(c) + ": " + why);
    }
    PanTiltHead open = heads_[c];
    open.pan_limits = {-4 * M_PI, 4 * M_PI};
    open.tilt_limits = {-M_PI, M_PI};
    unlimited_heads_.push_back(open);
    pan_[c].q = start[c].x();
    tilt_[c].q = start[c].y();
    HeadCommand& cmd = commands_[c];
    cmd.pan_rad = cmd.goal_pan_rad = start[c].x();
    cmd.tilt_rad = cmd.goal_tilt_rad = start[c].y();
  }
  predicted_.setConstant(NAN);
}

void TrackingController::SetLatency(double latency_s) {
  if (!(latency_s >= 0 && latency_s < 1.0)) {
    throw std::invalid_argument("TrackingController::SetLatency: latency_s must be in [0, 1), got " +
                                std::to_string(latency_s));
  }
  options_.latency_s = latency_s;
}

void TrackingController::SetRegion(int camera, AimRegion region) {
  if (camera < 0 || camera >= num_cameras()) {
    throw std::invalid_argument("TrackingController::SetRegion: camera " + std::to_string(camera) +
                                " out of range [0, " + std::to_string(num_cameras()) + ")");
  }
  for (int i : region.marker_indices) {
    if (i < 0) throw std::invalid_argument("TrackingController::SetRegion: negative marker index");
  }
  regions_[camera] = std::move(region);
}

void TrackingController::SetAvailable(int camera, bool available) {
  if (camera < 0 || camera >= num_cameras()) {
    throw std::invalid_argument("TrackingController::SetAvailable: camera " + std::to_string(camera) +
                                " out of range [0, " + std::to_string(num_cameras()) + ")");
  }
  if (available && !available_[camera]) resume_[camera] = true;
  if (!available) resume_[camera] = false;
  available_[camera] = available;
}

bool TrackingController::available(int camera) const {
  if (camera < 0 || camera >= num_cameras()) {
    throw std::invalid_argument("TrackingController::available: camera " + std::to_string(camera) +
                                " out of range [0, " + std::to_string(num_cameras()) + ")");
  }
  return available_[camera];
}

int TrackingController::num_covering() const {
  int n = 0;
  for (const HeadCommand& c : commands_) {
    n += c.available && c.mode == TrackMode::kTracking && c.reachable;
  }
  return n;
}

bool TrackingController::Centroid(const Eigen::Ref<const PointsX3>& markers, const AimRegion* region,
                                  Eigen::Vector3d* c) const {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  auto add = [&](Eigen::Index i) {
    const Eigen::Vector3d p = markers.row(i).transpose();
    if (p.allFinite()) {
      sum += p;
      ++n;
    }
  };
  if (region == nullptr || region->marker_indices.empty()) {
    for (Eigen::Index i = 0; i < markers.rows(); ++i) add(i);
  } else {
    for (int i : region->marker_indices) {
      if (i < markers.rows()) add(i);
    }
  }
  const int needed = region && !region->marker_indices.empty()
                         ? std::min<int>(options_.min_markers, region->marker_indices.size())
                         : options_.min_markers;
  if (n < needed || n == 0) return false;
  *c = sum / n + (region ? region->offset_mm : Eigen::Vector3d::Zero());
  return true;
}

void TrackingController::Aim(int c, const Eigen::Vector3d& target, HeadCommand* cmd) {
  cmd->target_in_world = target;
  AimResult r = AimAt(heads_[c], target, cmd->goal_pan_rad, cmd->goal_tilt_rad, 1e-9);
  cmd->reachable = r.ok;
  if (!r.ok) {
    // As near as the limits allow: the unconstrained pointing, clamped.
    r = AimAt(unlimited_heads_[c], target, cmd->goal_pan_rad, cmd->goal_tilt_rad, 1e-9);
    if (!r.ok) return;  // behind / degenerate: keep the goal
    const PanTiltHead& h = heads_[c];
    r.pan = std::clamp(r.pan, h.pan_limits.min, h.pan_limits.max);
    r.tilt = std::clamp(r.tilt, h.tilt_limits.min, h.tilt_limits.max);
  }
  if (std::abs(r.pan - cmd->goal_pan_rad) < options_.deadband_rad &&
      std::abs(r.tilt - cmd->goal_tilt_rad) < options_.deadband_rad) {
    return;
  }
  cmd->goal_pan_rad = r.pan;
  cmd->goal_tilt_rad = r.tilt;
}

void TrackingController::Follow(AxisProfile* p, double goal, double dt, double v_max, double a_max) {
  if (!(dt > 0)) return;
  const double e = goal - p->q;
  if (e == 0.0 && p->v == 0.0) return;
  // Fastest approach that can still brake at a_max in whole steps (stopping from v = n a dt
  // covers a dt^2 n (n + 1) / 2), and never past the goal in one step.
  const double adt = a_max * dt;
  const double v_brake = adt * (std::sqrt(0.25 + 2.0 * std::abs(e) / (adt * dt)) - 0.5);
  const double v_des = std::copysign(std::min({v_max, v_brake, std::abs(e) / dt}), e);
  const double dv = std::clamp(v_des - p->v, -adt, adt);
  p->v += dv;
  const double q_next = p->q + p->v * dt;
  if ((e > 0) == (q_next >= goal) || e == 0.0) {  // reaches (or would pass) the goal this step
    p->q = goal;
    p->v = 0.0;
    return;
  }
  p->q = q_next;
}

const std::vector<HeadCommand>& TrackingController::Update(const Eigen::Ref<const PointsX3>& markers,
                                                           int64_t timestamp_ns,
                                                           const std::vector<Eigen::Vector2d>& measured) {
  double dt = 0.0;
  if (has_last_) dt = std::max<double>(0.0, static_cast<double>(timestamp_ns - last_ns_) * 1e-9);
  has_last_ = true;
  last_ns_ = timestamp_ns;
  const int n = num_cameras();
  const bool has_measured = static_cast<int>(measured.size()) == n;
  for (int c = 0; c < n; ++c) {
    if (!resume_[c]) continue;
    resume_[c] = false;
    // Back from a fault: restart the profile at rest where the head is.
    HeadCommand& cmd = commands_[c];
    if (has_measured && measured[c].allFinite()) {
      cmd.goal_pan_rad = pan_[c].q = measured[c].x();
      cmd.goal_tilt_rad = tilt_[c].q = measured[c].y();
    }
    pan_[c].v = tilt_[c].v = 0.0;
  }

  Eigen::Vector3d centroid;
  const bool seen = Centroid(markers, nullptr, &centroid);
  if (seen) {
    if (mode_ == TrackMode::kTracking && dt > 0 && dt < 0.25) {
      const Eigen::Vector3d v = (centroid - last_centroid_) / dt;
      velocity_ = (1 - options_.velocity_smoothing) * velocity_ + options_.velocity_smoothing * v;
      const double speed = velocity_.norm();
      if (speed > options_.max_speed_mm_s) velocity_ *= options_.max_speed_mm_s / speed;
    } else {
      velocity_.setZero();
    }
    last_centroid_ = centroid;
    ever_seen_ = true;
    mode_ = TrackMode::kTracking;
    const Eigen::Vector3d lead = velocity_ * options_.latency_s;
    predicted_ = centroid + lead;
    for (int c = 0; c < n; ++c) {
      if (!available_[c]) continue;
      Eigen::Vector3d target = predicted_;
      if (regions_[c]) {
        Eigen::Vector3d rc;
        if (Centroid(markers, &*regions_[c], &rc)) target = rc + lead;
      }
      Aim(c, target, &commands_[c]);
    }
  } else {
    predicted_.setConstant(NAN);
    if (mode_ == TrackMode::kTracking) {
      mode_ = TrackMode::kHolding;
      lost_since_ns_ = timestamp_ns;
    }
    const double lost_s = static_cast<double>(timestamp_ns - lost_since_ns_) * 1e-9;
    if (mode_ == TrackMode::kHolding && (lost_s >= options_.lost_hold_s || !ever_seen_)) {
      mode_ = TrackMode::kSearching;
    }
    if (mode_ == TrackMode::kSearching) {
      // Lissajous 3:2 over the search rectangle, one phase per camera.
      const double phase = 2 * M_PI * std::max(0.0, lost_s - options_.lost_hold_s) / options_.search_period_s;
      const Eigen::Vector2d mid = 0.5 * (options_.search_min_mm + options_.search_max_mm);
      const Eigen::Vector2d half = 0.5 * (options_.search_max_mm - options_.search_min_mm);
      for (int c = 0; c < n; ++c) {
        if (!available_[c]) continue;
        const double phi = 2 * M_PI * c / n;
        const Eigen::Vector3d target(mid.x() + half.x() * std::sin(3 * phase + phi),
                                     mid.y() + half.y() * std::sin(2 * phase + 1.5 * phi),
                                     options_.search_height_mm);
        Aim(c, target, &commands_[c]);
      }
    }
  }
  for (int c = 0; c < n; ++c) {
    HeadCommand& cmd = commands_[c];
    cmd.available = available_[c];
    if (cmd.available) {
      Follow(&pan_[c], cmd.goal_pan_rad, dt, options_.max_velocity_rad_s, options_.max_acceleration_rad_s2);
      Follow(&tilt_[c], cmd.goal_tilt_rad, dt, options_.max_velocity_rad_s, options_.max_acceleration_rad_s2);
      cmd.pan_rad = pan_[c].q;
      cmd.tilt_rad = tilt_[c].q;
    }
    cmd.mode = mode_;
    if (options_.log_capacity > 0) {
      if (static_cast<int>(log_.size()) >= options_.log_capacity) {
        log_.erase(log_.begin(), log_.begin() + std::max(1, options_.log_capacity / 10));
      }
      TrackingLogEntry e;
      e.timestamp_ns = timestamp_ns;
      e.camera = c;
      e.mode = mode_;
      e.commanded_pan_rad = cmd.pan_rad;
      e.commanded_tilt_rad = cmd.tilt_rad;
      e.available = cmd.available;
      if (has_measured && measured[c].allFinite()) {
        e.has_measured = true;
        e.measured_pan_rad = measured[c].x();
        e.measured_tilt_rad = measured[c].y();
      }
      log_.push_back(e);
    }
  }
  return commands_;
}

}  // namespace ptm::hw

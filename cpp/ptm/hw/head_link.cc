#include "ptm/hw/head_link.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace ptm::hw {

const char* HeadStateName(HeadState state) {
  switch (state) {
    case HeadState::kIdle: return "idle";
    case HeadState::kOk: return "ok";
    case HeadState::kUnknown: return "unknown";
    case HeadState::kReconnecting: return "reconnecting";
    case HeadState::kShutdown: return "shutdown";
  }
  return "?";
}

const char* DriveStateName(DriveState state) {
  switch (state) {
    case DriveState::kOk: return "ok";
    case DriveState::kDisabled: return "disabled";
    case DriveState::kAlarm: return "alarm";
    case DriveState::kNotFollowing: return "not-following";
  }
  return "?";
}

bool HeadLinkOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(backoff_initial_ms > 0)) return fail("backoff_initial_ms: must be > 0");
  if (!(backoff_factor >= 1)) return fail("backoff_factor: must be >= 1");
  if (!(backoff_max_ms >= backoff_initial_ms)) return fail("backoff_max_ms: must be >= backoff_initial_ms");
  if (history_size < 2) return fail("history_size: must be >= 2");
  if (clock_sync_window < 1) return fail("clock_sync_window: must be >= 1");
  if (!(min_pan_rad < max_pan_rad)) return fail("min_pan_rad: must be < max_pan_rad");
  if (!(min_tilt_rad < max_tilt_rad)) return fail("min_tilt_rad: must be < max_tilt_rad");
  if (!(max_following_error_rad > 0)) {
    return fail("max_following_error_rad: must be > 0, got " +
                std::to_string(max_following_error_rad));
  }
  if (!(not_following_ms > 0 && not_following_ms <= 3.6e6)) {
    return fail("not_following_ms: must be in (0, 3600000], got " +
                std::to_string(not_following_ms));
  }
  if (!(enable_settle_ms >= 0 && enable_settle_ms <= 60000)) {
    return fail("enable_settle_ms: must be in [0, 60000], got " + std::to_string(enable_settle_ms));
  }
  return true;
}

HeadLink::HeadLink(std::string camera_id, DriverOptions driver, RegisterMap map,
                   HeadLinkOptions options, LogSink log)
    : camera_id_(std::move(camera_id)),
      options_(options),
      log_(std::move(log)),
      client_([&] {
        driver.name = camera_id_;  // every message names the camera
        return driver;
      }(), std::move(map)) {
  std::string why;
  if (!options_.Check(&why)) throw std::invalid_argument("HeadLink " + camera_id_ + ": " + why);
  const RegisterMap& m = client_.map();
  if (options_.use_driver_clock && m.timestamp.present()) {
    clock_wrap_ns_ = static_cast<int64_t>(std::ldexp(1.0, 16 * m.timestamp.num_words) * m.timestamp.scale);
    ResetClocks();
  }
  latch_active_ = options_.use_latch && m.has_latch() && m.latch_count.present();
  if (latch_active_) latch_count_span_ = m.latch_count.MaxCounts() - m.latch_count.MinCounts() + 1;
  options_.min_pan_rad = std::max(options_.min_pan_rad, m.min_position_rad);
  options_.max_pan_rad = std::min(options_.max_pan_rad, m.max_position_rad);
  options_.min_tilt_rad = std::max(options_.min_tilt_rad, m.min_position_rad);
  options_.max_tilt_rad = std::min(options_.max_tilt_rad, m.max_position_rad);
}

void HeadLink::Log(const std::string& line) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++num_log_lines_;
  }
  if (log_) {
    log_(line);
  } else {
    std::fprintf(stderr, "ptm hw: %s\n", line.c_str());
  }
}

void HeadLink::ResetClocks() {
  if (clock_wrap_ns_ <= 0) return;
  pan_clock_.emplace(clock_wrap_ns_, options_.clock_sync_window);
  tilt_clock_.emplace(clock_wrap_ns_, options_.clock_sync_window);
}

Status HeadLink::EnableBoth(int64_t now_ns) {
  for (Axis a : {Axis::kPan, Axis::kTilt}) {
    if (Status s = client_.SetEnabled(a, true); !s.ok()) return s;
  }
  enabled_by_link_ = true;
  enabled_at_ns_ = now_ns;
  awaiting_servo_on_ = true;
  has_target_ = false;  // a servo turned on holds where it is
  std::lock_guard<std::mutex> lock(mutex_);
  command_sent_ = !has_command_;  // so the latched target goes out again
  return Status::Ok();
}

Status HeadLink::ConnectAndEnable(int64_t now_ns) {
  if (Status s = client_.Connect(); !s.ok()) return s;
  ResetClocks();  // a driver that was restarted has restarted its clock
  // After a stop seen behind the link's back, a reconnection must not clear it (header comment).
  if (options_.enable_on_connect && !hold_enable_) {
    if (Status s = EnableBoth(now_ns); !s.ok()) return s;
  }
  if (options_.home_on_connect && !homed_once_ && !hold_enable_) {
    for (Axis a : {Axis::kPan, Axis::kTilt}) {
      if (Status s = client_.Home(a); !s.ok()) return s;
    }
    homed_once_ = true;
    enabled_by_link_ = true;  // homing turns the servo on
    enabled_at_ns_ = now_ns;
    awaiting_servo_on_ = true;
  }
  has_target_ = false;
  if (latch_active_) {
    // Continuous capture on every strobe edge; the counter restarts, so the base is taken anew.
    for (Axis a : {Axis::kPan, Axis::kTilt}) {
      if (Status s = client_.ArmLatch(a, /*continuous=*/true); !s.ok()) return s;
    }
    for (int a = 0; a < 2; ++a) {
      latch_based_[a] = latch_candidate_[a] = false;
      latch_last_count_[a] = -1;
      latch_ahead_[a] = 0;
    }
  }
  std::lock_guard<std::mutex> lock(mutex_);
  command_sent_ = !has_command_;  // re-send the latched target after every (re)connection
  return Status::Ok();
}

void HeadLink::RequestLatch(int64_t frame_index, int64_t exposure_ns, int64_t period_ns) {
  if (!latch_active_) return;
  std::optional<LatchRequest> dropped;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (frame_index <= last_latch_request_) return;  // asked already (at the trigger, say)
    last_latch_request_ = frame_index;
    latch_requests_.push_back(LatchRequest{frame_index, exposure_ns, period_ns});
    if (static_cast<int>(latch_requests_.size()) > kMaxPending) {
      dropped = latch_requests_.front();
      latch_requests_.pop_front();
    }
  }
  // kMaxPending frames behind: the link is blocked (a silent driver), that frame's read never came.
  if (dropped) FinishLatch({dropped->frame_index, LatchOutcome::kFailed});
}

bool HeadLink::latch_requested() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return !latch_requests_.empty();
}

void HeadLink::FinishLatch(LatchResult r) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++(r.outcome == LatchOutcome::kOk       ? num_latched_
       : r.outcome == LatchOutcome::kMissed ? num_latch_missed_
                                            : num_latch_failed_);
    latch_results_.push_back(r);
    while (latch_results_.size() > 32) latch_results_.pop_front();
  }
  if (latch_done_) latch_done_();
}

void HeadLink::ServiceLatch(int64_t now_ns) {
  std::deque<LatchRequest> reqs;
  HeadState state;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    reqs.swap(latch_requests_);
    state = state_;
  }
  if (reqs.empty()) return;
  auto finish_all = [&](LatchOutcome o) {
    for (const LatchRequest& q : reqs) FinishLatch({q.frame_index, o});
  };
  if (state != HeadState::kOk || !client_.connected()) {
    finish_all(LatchOutcome::kFailed);  // the pose is unknown anyway
    return;
  }
  LatchReading r[2];
  for (int a = 0; a < 2; ++a) {
    if (Status s = client_.ReadLatch(a == 0 ? Axis::kPan : Axis::kTilt, &r[a]); !s.ok()) {
      Fail(s, now_ns);  // as a failed poll: pose unknown, reconnection with back-off
      finish_all(LatchOutcome::kFailed);
      return;
    }
  }
  const auto wrap = [&](int64_t c) {
    return ((c % latch_count_span_) + latch_count_span_) % latch_count_span_;
  };
  // Per axis, the frame whose edge this reading holds (-1: none of the requests').
  int64_t frame_of[2] = {-1, -1};
  const LatchRequest& newest = reqs.back();
  for (int a = 0; a < 2; ++a) {
    const bool moved = r[a].count != latch_last_count_[a];
    latch_last_count_[a] = r[a].count;
    if (!r[a].stored) continue;
    if (latch_based_[a]) {
      for (const LatchRequest& q : reqs)
        if (wrap(r[a].count - latch_base_count_[a]) == wrap(q.frame_index - latch_base_frame_[a]))
          frame_of[a] = q.frame_index;
      if (frame_of[a] >= 0) {
        latch_ahead_[a] = 0;
        continue;
      }
      // A few edges ahead of the newest frame: a late reading, the next frames' edges already
      // captured (this frame is missed, the base stands), unless it keeps happening (an edge too
      // many). Behind it: an edge lost. Either way the base is taken anew.
      const int64_t ahead =
          wrap(r[a].count - latch_base_count_[a] - (newest.frame_index - latch_base_frame_[a]));
      if (ahead >= 1 && ahead <= kMaxPending && ++latch_ahead_[a] < kMaxPending) continue;
      latch_based_[a] = false;
      latch_ahead_[a] = 0;
    }
    // A candidate base from a reading that should hold the newest frame's edge alone (read
    // after its exposure, answered within a period of it, a new edge); confirmed by the next
    // such reading one edge per frame on, so that one reading delayed past the next edge (a
    // late frame's exposure close to the next one's) cannot shift the base.
    const bool unambiguous = r[a].request_start_ns >= newest.exposure_ns &&
                             r[a].request_end_ns < newest.exposure_ns + newest.period_ns && moved;
    if (!unambiguous) continue;
    if (latch_candidate_[a] && wrap(r[a].count - latch_candidate_count_[a]) ==
                                   wrap(newest.frame_index - latch_candidate_frame_[a])) {
      latch_based_[a] = true;
      latch_base_count_[a] = r[a].count;
      latch_base_frame_[a] = newest.frame_index;
      frame_of[a] = newest.frame_index;
      latch_candidate_[a] = false;
    } else {
      latch_candidate_[a] = true;
      latch_candidate_count_[a] = r[a].count;
      latch_candidate_frame_[a] = newest.frame_index;
    }
  }
  for (const LatchRequest& q : reqs) {
    LatchResult out{q.frame_index, LatchOutcome::kMissed};
    if (frame_of[0] == q.frame_index && frame_of[1] == q.frame_index) {
      out.outcome = LatchOutcome::kOk;
      out.pan_rad = r[0].position_rad;
      out.tilt_rad = r[1].position_rad;
    }
    FinishLatch(out);
  }
}

LatchResult HeadLink::LatchFor(int64_t frame_index) const {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto it = latch_results_.rbegin(); it != latch_results_.rend(); ++it)
    if (it->frame_index == frame_index) return *it;
  LatchResult r{frame_index, LatchOutcome::kPending};
  bool pending = false;
  for (const LatchRequest& q : latch_requests_) pending = pending || q.frame_index == frame_index;
  // Not pending and older than every result kept: forgotten, or never requested.
  if (!pending && !latch_results_.empty() && frame_index < latch_results_.back().frame_index)
    r.outcome = LatchOutcome::kMissed;
  return r;
}

int64_t HeadLink::num_latched() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return num_latched_;
}
int64_t HeadLink::num_latch_missed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return num_latch_missed_;
}
int64_t HeadLink::num_latch_failed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return num_latch_failed_;
}


bool HeadLink::Following(FollowWatch* w, double target, double actual, int64_t now_ns) const {
  const double e = target - actual;
  if (!(std::abs(e) > options_.max_following_error_rad)) {
    w->off_target = false;
    return true;
  }
  const int direction = e > 0 ? 1 : -1;
  if (!w->off_target) {
    *w = {true, direction, actual, now_ns};
    return true;
  }
  if (direction != w->direction) {  // the target moved past the axis: measure progress anew
    w->direction = direction;
    w->mark_rad = actual;
  } else if (direction * (actual - w->mark_rad) >= options_.max_following_error_rad) {
    w->mark_rad = actual;  // closing on the target: a slew, not a fault
    w->mark_ns = now_ns;
  }
  return static_cast<double>(now_ns - w->mark_ns) <= options_.not_following_ms * 1e6;
}

void HeadLink::UpdateDrive(const AxisReading& rp, const AxisReading& rt, int64_t now_ns) {
  const RegisterMap& m = client_.map();
  const bool servo_known = m.status.present() && m.status_enabled_bit >= 0;
  // Until the servos are first read on after the link's enable, an off is not yet a fault.
  const double since_enable_ms = static_cast<double>(now_ns - enabled_at_ns_) * 1e-6;
  if (awaiting_servo_on_ && ((servo_known && rp.enabled && rt.enabled) ||
                             since_enable_ms >= options_.enable_settle_ms)) {
    awaiting_servo_on_ = false;
  }
  std::string alarms, off, lagging;
  auto add = [](std::string* list, const std::string& item) {
    if (!list->empty()) *list += ", ";
    *list += item;
  };
  const struct {
    const char* name;
    const AxisReading& r;
    double target;
    FollowWatch* watch;
  } axes[] = {{"pan", rp, target_pan_, &pan_watch_}, {"tilt", rt, target_tilt_, &tilt_watch_}};
  for (const auto& a : axes) {
    char buf[96];
    if (a.r.alarm) {
      if (a.r.alarm_code != 0) {
        std::snprintf(buf, sizeof(buf), "%s alarm 0x%04X", a.name, a.r.alarm_code & 0xFFFF);
      } else {
        std::snprintf(buf, sizeof(buf), "%s alarm (status 0x%04X)", a.name,
                      a.r.status_word & 0xFFFF);
      }
      add(&alarms, buf);
    }
    const bool servo_on = servo_known ? a.r.enabled : enabled_by_link_;
    if (!servo_on && enabled_by_link_ && !awaiting_servo_on_) {
      add(&off, std::string(a.name) + " servo off");
    }
    if (servo_on && has_target_ && !a.r.alarm) {
      if (!Following(a.watch, a.target, a.r.position_rad, now_ns)) {
        std::snprintf(buf, sizeof(buf), "%s not following: %.3f rad off target for %.0f ms", a.name,
                      std::abs(a.target - a.r.position_rad), (now_ns - a.watch->mark_ns) * 1e-6);
        add(&lagging, buf);
      }
    } else {
      a.watch->off_target = false;
    }
  }
  DriveState state = DriveState::kOk;
  std::string detail;
  if (!alarms.empty()) {
    state = DriveState::kAlarm;
    detail = alarms;
  } else if (!off.empty()) {
    state = DriveState::kDisabled;
    detail = off;
  } else if (!lagging.empty()) {
    state = DriveState::kNotFollowing;
    detail = lagging;
  }
  if (state == DriveState::kAlarm || state == DriveState::kDisabled) {
    hold_enable_ = true;
  } else if (hold_enable_ && servo_known && rp.enabled && rt.enabled) {
    // Someone else lifted the stop (servos on, no alarm): aim again, from where it holds.
    hold_enable_ = false;
    has_target_ = false;
    std::lock_guard<std::mutex> lock(mutex_);
    command_sent_ = !has_command_;
  }
  DriveState previous;
  std::string previous_detail;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    previous = drive_;
    previous_detail = drive_detail_;
    drive_ = state;
    drive_detail_ = detail;
    if (previous == DriveState::kOk && state != DriveState::kOk) ++num_drive_faults_;
  }
  if (state == previous) return;
  std::ostringstream line;
  line << camera_id_ << ": ";
  if (previous == DriveState::kOk) {
    drive_fault_start_ns_ = now_ns;
    line << "drive " << DriveStateName(state) << ": " << detail
         << "; the head is not aimed until it recovers";
    if (hold_enable_) line << "; its servos are not re-enabled automatically";
  } else if (state == DriveState::kOk) {
    line << "drive ok again after " << (now_ns - drive_fault_start_ns_) / 1e6 << " ms (was "
         << DriveStateName(previous) << ": " << previous_detail << ")";
  } else {
    line << "drive now " << DriveStateName(state) << ": " << detail;
  }
  Log(line.str());
}

Status HeadLink::Cycle(int64_t now_ns, HeadSample* sample) {
  bool enable = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    enable = enable_requested_;
    enable_requested_ = false;
  }
  if (enable) {
    if (Status s = EnableBoth(now_ns); !s.ok()) {
      std::lock_guard<std::mutex> lock(mutex_);
      enable_requested_ = true;  // not done: try again on the next poll
      return s;
    }
    hold_enable_ = false;
    Log(camera_id_ + ": servos enabled on request");
  }
  bool send = false;
  double pan = 0, tilt = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    send = has_command_ && !command_sent_;
    pan = command_pan_;
    tilt = command_tilt_;
  }
  // A stopped drive gets no targets (a driver may execute a stored one when re-enabled).
  if (send && !hold_enable_) {
    if (Status s = client_.WriteTarget(Axis::kPan, pan); !s.ok()) return s;
    if (Status s = client_.WriteTarget(Axis::kTilt, tilt); !s.ok()) return s;
    has_target_ = true;
    target_pan_ = pan;
    target_tilt_ = tilt;
    std::lock_guard<std::mutex> lock(mutex_);
    if (command_pan_ == pan && command_tilt_ == tilt) command_sent_ = true;
  }
  AxisReading rp, rt;
  if (Status s = client_.ReadAxis(Axis::kPan, &rp); !s.ok()) return s;
  if (Status s = client_.ReadAxis(Axis::kTilt, &rt); !s.ok()) return s;
  auto outside = [&](const char* axis, double q, double lo, double hi) -> Status {
    if (q >= lo && q <= hi) return Status::Ok();
    std::ostringstream m;
    m << camera_id_ << " (" << client_.options().Endpoint() << ", " << axis << "): actual position "
      << q << " rad is outside the joint range [" << lo << ", " << hi << "]";
    return {StatusCode::kOutOfRange, m.str()};
  };
  if (Status s = outside("pan", rp.position_rad, options_.min_pan_rad, options_.max_pan_rad); !s.ok()) return s;
  if (Status s = outside("tilt", rt.position_rad, options_.min_tilt_rad, options_.max_tilt_rad); !s.ok()) return s;
  HeadSample& h = *sample;
  int64_t t_pan = rp.host_timestamp_ns, t_tilt = rt.host_timestamp_ns;
  if (pan_clock_ && rp.has_driver_timestamp && rt.has_driver_timestamp) {
    pan_clock_->Add(rp.host_timestamp_ns, rp.request_duration_ns, rp.driver_timestamp_ns);
    tilt_clock_->Add(rt.host_timestamp_ns, rt.request_duration_ns, rt.driver_timestamp_ns);
    t_pan = pan_clock_->ToHost(rp.driver_timestamp_ns);
    t_tilt = tilt_clock_->ToHost(rt.driver_timestamp_ns);
  }
  h.timestamp_ns = options_.stamp_with_poll_time ? now_ns : t_pan + (t_tilt - t_pan) / 2;
  h.has_driver_timestamp = rp.has_driver_timestamp;
  h.driver_timestamp_ns = rp.driver_timestamp_ns;
  h.pan_rad = rp.position_rad;
  h.tilt_rad = rt.position_rad;
  // Each axis was latched at its own time, a request apart (ms apart when the poller is preempted
  // between the two reads): bring both to the sample's one stamp with the velocity latched along.
  if (!options_.stamp_with_poll_time) {
    if (rp.has_velocity) h.pan_rad += rp.velocity_rad_s * 1e-9 * static_cast<double>(h.timestamp_ns - t_pan);
    if (rt.has_velocity) h.tilt_rad += rt.velocity_rad_s * 1e-9 * static_cast<double>(h.timestamp_ns - t_tilt);
  }
  h.pan_velocity_rad_s = rp.has_velocity ? rp.velocity_rad_s : NAN;
  h.tilt_velocity_rad_s = rt.has_velocity ? rt.velocity_rad_s : NAN;
  h.pan_status = rp.status_word;
  h.tilt_status = rt.status_word;
  h.pan_alarm = rp.alarm_code;
  h.tilt_alarm = rt.alarm_code;
  UpdateDrive(rp, rt, now_ns);
  return Status::Ok();
}

void HeadLink::Fail(const Status& s, int64_t now_ns) {
  HeadState previous;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    previous = state_;
    ++num_failed_attempts_;
    last_error_ = s.message;
    latest_.reset();
    if (previous == HeadState::kOk) ++num_faults_;
    state_ = client_.connected() ? HeadState::kUnknown : HeadState::kReconnecting;
  }
  ++attempts_in_fault_;
  if (previous == HeadState::kOk || previous == HeadState::kIdle) {
    backoff_ms_ = options_.backoff_initial_ms;
    fault_start_ns_ = now_ns;
    attempts_in_fault_ = 1;
    Log(camera_id_ + ": head pose unknown (" + StatusCodeName(s.code) + "): " + s.message +
        "; retrying with back-off");
  } else {
    backoff_ms_ = std::min(backoff_ms_ * options_.backoff_factor, options_.backoff_max_ms);
  }
  next_attempt_ns_ = now_ns + static_cast<int64_t>(backoff_ms_ * 1e6);
}

HeadState HeadLink::Poll(int64_t now_ns) {
  HeadState state = State();
  if (state == HeadState::kShutdown) return state;
  if (state != HeadState::kOk && now_ns < next_attempt_ns_) return state;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++num_polls_;
  }
  if (!client_.connected()) {
    if (Status s = ConnectAndEnable(now_ns); !s.ok()) {
      Fail(s, now_ns);
      return State();
    }
  }
  HeadSample sample;
  if (Status s = Cycle(now_ns, &sample); !s.ok()) {
    Fail(s, now_ns);
    return State();
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    latest_ = sample;
    history_.push_back(sample);
    while (static_cast<int>(history_.size()) > options_.history_size) history_.pop_front();
    state_ = HeadState::kOk;
  }
  if (state == HeadState::kUnknown || state == HeadState::kReconnecting) {
    std::ostringstream m;
    m << camera_id_ << ": head pose known again after " << attempts_in_fault_
      << " failed attempt(s) over " << (now_ns - fault_start_ns_) / 1e6 << " ms";
    Log(m.str());
    attempts_in_fault_ = 0;
  }
  backoff_ms_ = 0.0;
  return HeadState::kOk;
}

void HeadLink::Command(double pan_rad, double tilt_rad) {
  if (!std::isfinite(pan_rad) || !std::isfinite(tilt_rad)) return;
  pan_rad = std::clamp(pan_rad, options_.min_pan_rad, options_.max_pan_rad);
  tilt_rad = std::clamp(tilt_rad, options_.min_tilt_rad, options_.max_tilt_rad);
  std::lock_guard<std::mutex> lock(mutex_);
  if (has_command_ && pan_rad == command_pan_ && tilt_rad == command_tilt_) return;
  has_command_ = true;
  command_sent_ = false;
  command_pan_ = pan_rad;
  command_tilt_ = tilt_rad;
}

std::optional<HeadSample> HeadLink::LatestSample() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (state_ != HeadState::kOk) return std::nullopt;
  return latest_;
}

HeadState HeadLink::State() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return state_;
}

DriveState HeadLink::Drive() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return drive_;
}

std::string HeadLink::drive_detail() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return drive_detail_;
}

void HeadLink::RequestEnable() {
  std::lock_guard<std::mutex> lock(mutex_);
  enable_requested_ = true;
}

InterpolatedAngles HeadLink::AnglesAt(int64_t t_ns, const InterpolationOptions& options) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return InterpolateHeadAngles(history_, t_ns, options);
}

std::vector<HeadSample> HeadLink::History() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return {history_.begin(), history_.end()};
}

Status HeadLink::Shutdown() {
  if (State() == HeadState::kShutdown) return Status::Ok();
  Status result;
  std::ostringstream m;
  if (!client_.connected()) result = client_.Connect();
  if (result.ok()) {
    // Hold: the target becomes the measured angle, so the servo stops where it is.
    AxisReading r[2];
    for (Axis a : {Axis::kPan, Axis::kTilt}) {
      Status s = client_.ReadAxis(a, &r[static_cast<int>(a)]);
      if (s.ok()) s = client_.WriteTarget(a, r[static_cast<int>(a)].position_rad);
      if (!s.ok() && result.ok()) result = s;
    }
    // Then servo off, whatever the hold did.
    for (Axis a : {Axis::kPan, Axis::kTilt}) {
      if (!client_.connected()) client_.Connect();
      Status s = client_.SetEnabled(a, false);
      if (!s.ok() && result.ok()) result = s;
    }
    if (result.ok()) {
      m << camera_id_ << ": shutdown: held at pan " << r[0].position_rad << " tilt "
        << r[1].position_rad << " rad, servos disabled";
    }
  }
  if (!result.ok()) m << camera_id_ << ": shutdown incomplete: " << result.message;
  client_.Close();
  enabled_by_link_ = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    state_ = HeadState::kShutdown;
    latest_.reset();
  }
  Log(m.str());
  return result;
}

std::string HeadLink::last_error() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_error_;
}
int64_t HeadLink::num_polls() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return num_polls_;
}
int64_t HeadLink::num_faults() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return num_faults_;
}
int64_t HeadLink::num_drive_faults() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return num_drive_faults_;
}
int64_t HeadLink::num_failed_attempts() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return num_failed_attempts_;
}
int64_t HeadLink::num_log_lines() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return num_log_lines_;
}

}  // namespace ptm::hw

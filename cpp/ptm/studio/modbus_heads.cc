#include "ptm/studio/modbus_heads.h"

#include <cstdio>
#include <stdexcept>

namespace ptm::studio {

namespace {
hw::HeadLinkOptions LinkOptions(const Camera& cam) {
  hw::HeadLinkOptions o;
  // DrainSamples copies the link's history every frame; the pipeline keeps its own longer one,
  // so a short history (~0.1 s at the poll rate) is enough here and keeps that copy small.
  o.history_size = 64;
  o.min_pan_rad = cam.head().pan_limits.min - 0.05;
  o.max_pan_rad = cam.head().pan_limits.max + 0.05;
  o.min_tilt_rad = cam.head().tilt_limits.min - 0.05;
  o.max_tilt_rad = cam.head().tilt_limits.max + 0.05;
  return o;
}
hw::LogSink Logger() {
  return [](const std::string& line) { std::fprintf(stderr, "\nptmocap-studio: %s\n", line.c_str()); };
}
}  // namespace

ModbusHeads::ModbusHeads(std::vector<std::string> ids, std::vector<hw::DriverOptions> drivers,
                         std::vector<hw::RegisterMap> maps, std::vector<Camera> cameras,
                         ModbusHeadsOptions options) {
  if (maps.size() != ids.size()) {
    throw std::invalid_argument("ModbusHeads: " + std::to_string(maps.size()) + " register maps for " +
                                std::to_string(ids.size()) + " cameras");
  }
  for (size_t c = 0; c < ids.size(); ++c) {
    drivers[c].response_timeout_ms = options.response_timeout_ms;
    links_.push_back(std::make_unique<hw::HeadLink>(ids[c], drivers[c], maps[c], LinkOptions(cameras[c]),
                                                    Logger()));
  }
  drained_until_.assign(links_.size(), INT64_MIN);
  std::vector<hw::HeadLink*> raw;
  for (auto& l : links_) raw.push_back(l.get());
  poller_ = std::make_unique<hw::HeadPoller>(raw, options.poll_rate_hz);
  WireLatchCallbacks();
}

void ModbusHeads::WireLatchCallbacks() {
  for (auto& l : links_) {
    l->SetLatchCallback([this] {
      {
        std::lock_guard<std::mutex> lock(latch_mu_);
        ++latch_seq_;
      }
      latch_cv_.notify_all();
    });
  }
}

void ModbusHeads::WaitForLatch(int64_t timeout_ns) {
  std::unique_lock<std::mutex> lock(latch_mu_);
  const uint64_t seq = latch_seq_;
  latch_cv_.wait_for(lock, std::chrono::nanoseconds(timeout_ns), [&] { return latch_seq_ != seq; });
}

std::unique_ptr<ModbusHeads> ModbusHeads::Simulated(std::vector<std::string> ids,
                                                    std::vector<sim::MotorPair> motors,
                                                    std::vector<Eigen::Vector2d> home,
                                                    std::vector<Camera> cameras,
                                                    ModbusHeadsOptions options, std::string* why,
                                                    std::vector<hw::RegisterMap> maps) {
  std::unique_ptr<ModbusHeads> h(new ModbusHeads());
  if (maps.empty()) maps.assign(ids.size(), hw::RegisterMap::Default());
  if (maps.size() != ids.size()) {
    *why = std::to_string(maps.size()) + " register maps for " + std::to_string(ids.size()) + " cameras";
    return nullptr;
  }
  for (size_t c = 0; c < ids.size(); ++c) {
    const hw::RegisterMap& map = maps[c];
    hw::SimDriverServerOptions so;
    so.port = 0;  // a free loopback port
    so.pan_motor = motors[c].pan;
    so.tilt_motor = motors[c].tilt;
    so.initial_pan_rad = so.home_pan_rad = home[c].x();
    so.initial_tilt_rad = so.home_tilt_rad = home[c].y();
    so.start_enabled = false;  // the client enables, as with a real driver
    so.realtime = true;
    auto server = std::make_unique<hw::SimDriverServer>(so, map);
    const hw::Status st = server->Start();
    if (!st.ok()) {
      *why = "simulated motor driver of " + ids[c] + ": " + st.message;
      return nullptr;
    }
    hw::DriverOptions d;
    d.host = "127.0.0.1";
    d.port = server->port();
    d.pan_unit = so.pan_unit;
    d.tilt_unit = so.tilt_unit;
    d.response_timeout_ms = options.response_timeout_ms;
    h->links_.push_back(std::make_unique<hw::HeadLink>(ids[c], d, map, LinkOptions(cameras[c]), Logger()));
    h->servers_.push_back(std::move(server));
  }
  h->drained_until_.assign(h->links_.size(), INT64_MIN);
  std::vector<hw::HeadLink*> raw;
  for (auto& l : h->links_) raw.push_back(l.get());
  h->poller_ = std::make_unique<hw::HeadPoller>(raw, options.poll_rate_hz);
  h->WireLatchCallbacks();
  return h;
}

ModbusHeads::~ModbusHeads() { Shutdown(); }

void ModbusHeads::Start() { poller_->Start(); }

void ModbusHeads::DrainSamples(int c, std::vector<EncoderSampleRecord>* out) {
  std::lock_guard<std::mutex> lock(mu_);
  for (const hw::HeadSample& s : links_.at(c)->History()) {
    if (s.timestamp_ns <= drained_until_[c]) continue;
    out->push_back({s.timestamp_ns, s.pan_rad, s.tilt_rad});
    drained_until_[c] = s.timestamp_ns;
  }
}

void ModbusHeads::Command(int c, double pan, double tilt) { links_.at(c)->Command(pan, tilt); }

std::string ModbusHeads::State(int c) const {
  const hw::HeadLink& l = *links_.at(c);
  const hw::HeadState s = l.State();
  if (s != hw::HeadState::kOk) return hw::HeadStateName(s);
  const hw::DriveState d = l.Drive();
  return d == hw::DriveState::kOk ? "ok" : hw::DriveStateName(d);
}

bool ModbusHeads::Responsive(int c) const { return links_.at(c)->State() == hw::HeadState::kOk; }

bool ModbusHeads::Aimable(int c) const {
  const hw::HeadLink& l = *links_.at(c);
  return l.State() == hw::HeadState::kOk && l.Drive() == hw::DriveState::kOk;
}

void ModbusHeads::RequestLatch(int64_t frame_index, int64_t exposure_ns, int64_t period_ns) {
  for (int c = 0; c < num_heads(); ++c) {
    poller_->RequestLatch(c, frame_index, exposure_ns, period_ns);
  }
}

LatchedPose ModbusHeads::Latched(int c, int64_t frame_index, double* pan, double* tilt) {
  const hw::LatchResult r = links_.at(c)->LatchFor(frame_index);
  switch (r.outcome) {
    case hw::LatchOutcome::kPending: return LatchedPose::kPending;
    case hw::LatchOutcome::kMissed: return LatchedPose::kMissed;
    case hw::LatchOutcome::kFailed: return LatchedPose::kFailed;
    case hw::LatchOutcome::kOk: break;
  }
  *pan = r.pan_rad;
  *tilt = r.tilt_rad;
  return LatchedPose::kOk;
}

void ModbusHeads::Strobe(int64_t frame_index, int64_t t_ns, int64_t period_ns) {
  for (auto& s : servers_) s->FireLatchInput(t_ns);
  RequestLatch(frame_index, t_ns, period_ns);
}

bool ParseDriverFault(const std::string& kind, DriverFault* out) {
  static const std::pair<const char*, DriverFault> kKinds[] = {
      {"silent", DriverFault::kSilent},   {"disconnect", DriverFault::kDisconnect},
      {"reset", DriverFault::kReset},     {"disable", DriverFault::kDisable},
      {"alarm", DriverFault::kAlarm},     {"exception", DriverFault::kException}};
  for (const auto& [name, f] : kKinds)
    if (kind == name) {
      *out = f;
      return true;
    }
  return false;
}

bool ModbusHeads::InjectFault(int c, DriverFault fault, bool begin, double duration_ms,
                              std::string* why) {
  hw::SimDriverServer* s = server(c);
  if (!s) {
    *why = "driver faults can be injected into simulated drivers only";
    return false;
  }
  switch (fault) {
    case DriverFault::kSilent:
      s->SetFault(begin ? hw::ServerFault::kSilent : hw::ServerFault::kNone);
      return true;
    case DriverFault::kDisconnect:
      s->SetFault(begin ? hw::ServerFault::kDisconnect : hw::ServerFault::kNone);
      return true;
    case DriverFault::kException:
      s->SetFault(begin ? hw::ServerFault::kException : hw::ServerFault::kNone);
      return true;
    case DriverFault::kReset:
      // A power cycle: back after the boot time, and the link re-enables it as it reconnects.
      if (begin) s->Reset(duration_ms);
      return true;
    case DriverFault::kAlarm:
      if (begin) {
        s->SetAlarm(hw::Axis::kTilt, 0x31);
      } else {
        s->ClearAlarm(hw::Axis::kTilt);
        links_.at(c)->RequestEnable();  // the operator's re-enable after clearing it
      }
      return true;
    case DriverFault::kDisable: {
      if (!begin) {
        links_.at(c)->RequestEnable();
        return true;
      }
      // A second Modbus client turns both servos off behind the link's back.
      hw::DriverOptions d = links_.at(c)->client().options();
      hw::DriverClient other(d, links_.at(c)->client().map());
      hw::Status st = other.Connect();
      if (st.ok()) st = other.SetEnabled(hw::Axis::kPan, false);
      if (st.ok()) st = other.SetEnabled(hw::Axis::kTilt, false);
      if (!st.ok()) *why = "disabling " + links_.at(c)->camera_id() + "'s driver: " + st.message;
      return st.ok();
    }
  }
  return false;
}

int64_t ModbusHeads::fault_count() const {
  int64_t n = 0;
  for (const auto& l : links_) n += l->num_faults();
  return n;
}

void ModbusHeads::Shutdown() {
  std::lock_guard<std::mutex> lock(mu_);
  if (shut_down_) return;
  shut_down_ = true;
  if (poller_) poller_->Stop();
  for (auto& l : links_) l->Shutdown();  // hold position, then disable
  for (auto& s : servers_) s->Stop();
}

bool ModbusHeads::TrueAngles(int c, double* pan, double* tilt) const {
  if (c >= static_cast<int>(servers_.size())) return false;
  servers_[c]->AdvanceToNow();
  *pan = servers_[c]->true_angle_rad(hw::Axis::kPan);
  *tilt = servers_[c]->true_angle_rad(hw::Axis::kTilt);
  return true;
}

bool ModbusHeads::TrueAnglesAt(int c, int64_t t_ns, double* pan, double* tilt) const {
  if (c >= static_cast<int>(servers_.size())) return false;
  return servers_[c]->TrueAnglesAt(t_ns, pan, tilt);
}

}  // namespace ptm::studio

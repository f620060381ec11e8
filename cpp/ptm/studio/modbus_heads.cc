#include "ptm/studio/modbus_heads.h"

#include <cstdio>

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
                         hw::RegisterMap map, std::vector<Camera> cameras, ModbusHeadsOptions options) {
  for (size_t c = 0; c < ids.size(); ++c) {
    drivers[c].response_timeout_ms = options.response_timeout_ms;
    links_.push_back(std::make_unique<hw::HeadLink>(ids[c], drivers[c], map, LinkOptions(cameras[c]),
                                                    Logger()));
  }
  drained_until_.assign(links_.size(), INT64_MIN);
  std::vector<hw::HeadLink*> raw;
  for (auto& l : links_) raw.push_back(l.get());
  poller_ = std::make_unique<hw::HeadPoller>(raw, options.poll_rate_hz);
}

std::unique_ptr<ModbusHeads> ModbusHeads::Simulated(std::vector<std::string> ids,
                                                    std::vector<sim::MotorPair> motors,
                                                    std::vector<Eigen::Vector2d> home,
                                                    std::vector<Camera> cameras,
                                                    ModbusHeadsOptions options, std::string* why) {
  std::unique_ptr<ModbusHeads> h(new ModbusHeads());
  const hw::RegisterMap map = hw::RegisterMap::Default();
  for (size_t c = 0; c < ids.size(); ++c) {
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
  const hw::HeadState s = links_.at(c)->State();
  return s == hw::HeadState::kOk ? "ok" : hw::HeadStateName(s);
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

}  // namespace ptm::studio

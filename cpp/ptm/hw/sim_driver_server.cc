#include "ptm/hw/sim_driver_server.h"

#include <arpa/inet.h>
#include <modbus.h>
#include <netinet/in.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <vector>

namespace ptm::hw {

const char* ServerFaultName(ServerFault fault) {
  switch (fault) {
    case ServerFault::kNone: return "none";
    case ServerFault::kSilent: return "silent";
    case ServerFault::kException: return "exception";
    case ServerFault::kDisconnect: return "disconnect";
    case ServerFault::kOutOfRange: return "out_of_range";
  }
  return "?";
}

struct SimDriverServer::AxisState {
  modbus_mapping_t* mapping = nullptr;
  bool enabled = false;
  bool homed = false;
  bool homing = false;
  double home_rad = 0.0;
  double stored_target_rad = 0.0;  // last target written (executed only while enabled)
  double target_velocity_rad_s = 0.0;  // stored; the motor model's profile limits are fixed
  bool alarm = false;
  int alarm_code = 0;
  bool stuck = false;  // the axis holds where it is whatever the target
  int64_t prev_control = 0;  // AZ / CiA 402: last control word, for rising edges
  Cia402State cia = Cia402State::kSwitchOnDisabled;
  bool setpoint_ack = false;  // CiA 402 statusword bit 12 in profile position mode
  int64_t prev_latch_control = 0;
  bool latch_armed = false;  // touch probe 1 waits for the input's rising edge
  bool latch_continuous = false;  // 60B8h bit 1: every edge captured (else the first only)
  int64_t latch_count = 0;  // 60D5h: positive edges captured since the probe was switched on
  std::vector<int> clients;
};

bool SimDriverServerOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (port < 0 || port > 65535) return fail("port: must be 0..65535, got " + std::to_string(port));
  if (host.rfind("127.", 0) != 0 && host != "localhost") {
    return fail("host: the simulated driver serves loopback only, got '" + host + "'");
  }
  if (pan_unit == tilt_unit) return fail("pan_unit and tilt_unit must differ");
  for (int u : {pan_unit, tilt_unit}) {
    if (u < 0 || u > 255) return fail("unit ids must be 0..255, got " + std::to_string(u));
  }
  std::string w;
  if (!pan_motor.Check(&w)) return fail("pan_motor: " + w);
  if (!tilt_motor.Check(&w)) return fail("tilt_motor: " + w);
  return true;
}

namespace {
int MappingSize(const RegisterMap& m, RegisterTable table) {
  int n = 1;
  for (const RegisterField* f : {&m.target_position, &m.target_velocity, &m.actual_position,
                                 &m.actual_velocity, &m.status, &m.alarm, &m.control, &m.timestamp,
                                 &m.mode, &m.trigger, &m.latch_control, &m.latch_status,
                                 &m.latch_position, &m.latch_count}) {
    if (f->present() && f->table == table) n = std::max(n, f->address + f->num_words);
  }
  return n;
}

uint16_t* Words(modbus_mapping_t* mp, const RegisterField& f) {
  return f.table == RegisterTable::kHolding ? mp->tab_registers + f.address
                                            : mp->tab_input_registers + f.address;
}

void Put(modbus_mapping_t* mp, const RegisterField& f, double value) {
  if (!f.present()) return;
  int64_t c;
  if (!f.ToCounts(value, &c)) c = value > f.offset ? f.MaxCounts() : f.MinCounts();
  f.EncodeCounts(c, Words(mp, f));
}
}  // namespace

SimDriverServer::SimDriverServer(SimDriverServerOptions options, RegisterMap map)
    : options_(std::move(options)),
      map_(std::move(map)),
      unit_(options_.pan_motor, options_.tilt_motor, options_.initial_pan_rad,
            options_.initial_tilt_rad) {
  std::string why;
  if (!options_.Check(&why)) throw std::invalid_argument("SimDriverServer: " + why);
  if (!map_.Check(&why)) throw std::invalid_argument("SimDriverServer: register map: " + why);
  unit_.KeepHistory(kTrueAngleHistoryNs);
  const int nh = MappingSize(map_, RegisterTable::kHolding);
  const int ni = MappingSize(map_, RegisterTable::kInput);
  for (int a = 0; a < 2; ++a) {
    axes_[a] = new AxisState;
    axes_[a]->mapping = modbus_mapping_new(0, 0, nh, ni);
    axes_[a]->enabled = options_.start_enabled;
    axes_[a]->home_rad = a == 0 ? options_.home_pan_rad : options_.home_tilt_rad;
    axes_[a]->stored_target_rad = a == 0 ? options_.initial_pan_rad : options_.initial_tilt_rad;
    if (axes_[a]->mapping == nullptr) throw std::runtime_error("SimDriverServer: out of memory");
    UpdateInputs(a);
    if (map_.profile == DriveProfile::kCia402 && options_.start_enabled) {
      axes_[a]->cia = Cia402State::kOperationEnabled;
    }
    PutControl(a);
    Put(axes_[a]->mapping, map_.target_position, axes_[a]->stored_target_rad);
  }
  ctx_ = modbus_new_tcp(options_.host.c_str(), options_.port);
  if (ctx_ == nullptr) throw std::runtime_error("SimDriverServer: modbus_new_tcp failed");
}

SimDriverServer::~SimDriverServer() {
  Stop();
  for (AxisState* a : axes_) {
    if (a) modbus_mapping_free(a->mapping);
    delete a;
  }
  if (ctx_) modbus_free(ctx_);
}

bool SimDriverServer::OpenListener(std::string* why) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    *why = std::string("socket: ") + strerror(errno);
    return false;
  }
  const int yes = 1;
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port_));
  const std::string host = options_.host == "localhost" ? "127.0.0.1" : options_.host;
  if (inet_pton(AF_INET, host.c_str(), &addr.sin_addr) != 1) {
    close(fd);
    *why = "bad address '" + options_.host + "'";
    return false;
  }
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 || listen(fd, 8) != 0) {
    *why = "bind/listen " + host + ":" + std::to_string(port_) + ": " + strerror(errno);
    close(fd);
    return false;
  }
  socklen_t len = sizeof(addr);
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  port_ = ntohs(addr.sin_port);
  listen_fd_ = fd;
  return true;
}

Status SimDriverServer::Start() {
  if (running_) return Status::Ok();
  port_ = options_.port;
  std::string why;
  if (!OpenListener(&why)) return {StatusCode::kConnection, "SimDriverServer: " + why};
  start_ns_ = SteadyNowNs();
  stop_ = false;
  running_ = true;
  thread_ = std::thread([this] { Run(); });
  return Status::Ok();
}

void SimDriverServer::Stop() {
  if (!running_) return;
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  CloseAll();
  running_ = false;
}

void SimDriverServer::CloseAll() {
  for (AxisState* a : axes_) {
    for (int fd : a->clients) close(fd);
    a->clients.clear();
  }
  if (listen_fd_ >= 0) close(listen_fd_);
  listen_fd_ = -1;
}

void SimDriverServer::SetFault(ServerFault fault) { fault_ = fault; }

void SimDriverServer::DelayReplies(int count, double delay_ms) {
  reply_delay_us_ = static_cast<int64_t>(delay_ms * 1e3);
  delayed_replies_ = count;
}

void SimDriverServer::AdvanceTo(int64_t t_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  unit_.AdvanceTo(t_ns);
}

void SimDriverServer::AdvanceWall() {
  if (!options_.realtime) return;
  std::lock_guard<std::mutex> lock(mutex_);
  unit_.AdvanceTo(SteadyNowNs() - start_ns_);
}

bool SimDriverServer::TrueAnglesAt(int64_t t_ns, double* pan_rad, double* tilt_rad) {
  std::lock_guard<std::mutex> lock(mutex_);
  int64_t t = t_ns;
  if (options_.realtime) {
    t = t_ns - start_ns_;
    unit_.AdvanceTo(std::min(t, SteadyNowNs() - start_ns_));  // never ahead of the wall clock
  }
  return unit_.AnglesAt(t, pan_rad, tilt_rad);
}

void SimDriverServer::DoReset() {
  CloseAll();
  std::lock_guard<std::mutex> lock(mutex_);
  const double pan = unit_.pan().angle_rad(), tilt = unit_.tilt().angle_rad();
  unit_.Reset(pan, tilt, 0);
  start_ns_ = SteadyNowNs();
  boot_until_ns_ = start_ns_ + reset_boot_ns_.load();
  for (int a = 0; a < 2; ++a) {
    AxisState& s = *axes_[a];
    s.enabled = s.homed = s.homing = s.alarm = s.stuck = false;
    s.alarm_code = 0;
    s.cia = Cia402State::kSwitchOnDisabled;
    s.setpoint_ack = false;
    s.latch_armed = s.latch_continuous = false;  // the touch probe is off after a reset
    s.latch_count = s.prev_latch_control = 0;
    Put(s.mapping, map_.latch_control, 0);
    Put(s.mapping, map_.latch_status, 0);
    Put(s.mapping, map_.latch_count, 0);
    s.stored_target_rad = a == 0 ? pan : tilt;
    PutControl(a);
    Put(s.mapping, map_.target_position, s.stored_target_rad);
    UpdateInputs(a);
  }
  ++num_resets_;
}

void SimDriverServer::Reset(double boot_ms) {
  reset_boot_ns_ = static_cast<int64_t>(std::max(0.0, boot_ms) * 1e6);
  if (!running_) {
    DoReset();
    return;
  }
  const int64_t done = num_resets_.load() + 1;
  reset_requested_ = true;
  while (num_resets_.load() < done && running_) usleep(200);
}

void SimDriverServer::SetAlarm(Axis axis, int code) {
  if (code < 1 || code > 65535) {
    throw std::invalid_argument("SimDriverServer::SetAlarm: code must be 1..65535, got " +
                                std::to_string(code));
  }
  std::lock_guard<std::mutex> lock(mutex_);
  const int a = static_cast<int>(axis);
  AxisState& s = *axes_[a];
  sim::MotorAxis& m = a == 0 ? unit_.pan() : unit_.tilt();
  s.alarm = true;
  s.alarm_code = code;
  s.enabled = s.homing = false;  // a driver in alarm turns its servo off
  s.cia = Cia402State::kFault;
  m.SetTarget(m.angle_rad());
  if (map_.profile == DriveProfile::kCommandValue) PutControl(a);
  UpdateInputs(a);
}

void SimDriverServer::ClearAlarm(Axis axis) {
  std::lock_guard<std::mutex> lock(mutex_);
  const int a = static_cast<int>(axis);
  axes_[a]->alarm = false;
  axes_[a]->alarm_code = 0;
  UpdateInputs(a);
}

void SimDriverServer::SetStuck(Axis axis, bool stuck) {
  std::lock_guard<std::mutex> lock(mutex_);
  const int a = static_cast<int>(axis);
  AxisState& s = *axes_[a];
  sim::MotorAxis& m = a == 0 ? unit_.pan() : unit_.tilt();
  if (stuck == s.stuck) return;
  s.stuck = stuck;
  if (stuck) {
    m.SetTarget(m.angle_rad());
  } else if (s.enabled) {
    m.SetTarget(s.homing ? s.home_rad : s.stored_target_rad);
  }
}

int SimDriverServer::alarm_code(Axis axis) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return axes_[static_cast<int>(axis)]->alarm_code;
}

bool SimDriverServer::stuck(Axis axis) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return axes_[static_cast<int>(axis)]->stuck;
}

int64_t SimDriverServer::now_ns() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return unit_.pan().timestamp_ns();
}

sim::PanTiltReading SimDriverServer::ReadEncoders() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return unit_.ReadEncoders();
}

double SimDriverServer::true_angle_rad(Axis axis) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return axis == Axis::kPan ? unit_.pan().angle_rad() : unit_.tilt().angle_rad();
}

double SimDriverServer::target_rad(Axis axis) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return axis == Axis::kPan ? unit_.pan().target_rad() : unit_.tilt().target_rad();
}

bool SimDriverServer::enabled(Axis axis) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return axes_[static_cast<int>(axis)]->enabled;
}

// Called with mutex_ held: the control register as the driver shows it (the example map reads
// back the servo state; AZ and CiA 402 read back what was written, as those drivers do).
void SimDriverServer::PutControl(int a) {
  AxisState& s = *axes_[a];
  int64_t c = 0;
  switch (map_.profile) {
    case DriveProfile::kCommandValue:
      c = s.enabled ? map_.control_enable : map_.control_disable;
      break;
    case DriveProfile::kOrientalAz:
      c = s.enabled ? map_.control_enable : map_.control_disable;
      break;
    case DriveProfile::kCia402:
      c = s.cia == Cia402State::kOperationEnabled ? 0x0F : 0;
      break;
  }
  Put(s.mapping, map_.control, static_cast<double>(c));
  s.prev_control = c;
}

// Called with mutex_ held.
void SimDriverServer::UpdateInputs(int a) {
  AxisState& s = *axes_[a];
  const sim::MotorAxis& m = a == 0 ? unit_.pan() : unit_.tilt();
  const sim::EncoderReading e = m.ReadEncoder();
  double position = e.angle_rad;
  if (fault_ == ServerFault::kOutOfRange) position = map_.max_position_rad + 1.0;
  Put(s.mapping, map_.actual_position, position);
  Put(s.mapping, map_.actual_velocity, m.velocity_rad_s());
  if (map_.timestamp.present()) {
    // The driver clock in its own counts, wrapping at the register width.
    const int64_t counts = static_cast<int64_t>(
        std::floor((static_cast<double>(e.timestamp_ns) - map_.timestamp.offset) / map_.timestamp.scale));
    const int64_t span = map_.timestamp.num_words == 2 ? (int64_t{1} << 32) : (int64_t{1} << 16);
    map_.timestamp.EncodeCounts(counts % span, Words(s.mapping, map_.timestamp));
  }
  if (s.homing && std::abs(m.angle_rad() - s.home_rad) < 1e-3 && std::abs(m.velocity_rad_s()) < 1e-2) {
    s.homing = false;
    s.homed = true;
  }
  const bool moving = std::abs(m.velocity_rad_s()) > 1e-3 || std::abs(m.target_rad() - m.angle_rad()) > 1e-4;
  int word = 0;
  auto set = [&word](int bit, bool v) {
    if (bit >= 0 && v) word |= 1 << bit;
  };
  if (map_.profile == DriveProfile::kCia402) {
    // CiA 402 statusword: state bits 0-6, remote 9, target reached 10, bit 12 by mode.
    static constexpr int kStateBits[] = {0x0040, 0x0031, 0x0033, 0x0037, 0x0008};
    word = kStateBits[static_cast<int>(s.cia)] | (1 << 9);
    set(10, !moving);
    const int64_t mode = map_.mode.DecodeCounts(Words(s.mapping, map_.mode));
    set(12, mode == 6 ? (s.homed && !s.homing) : s.setpoint_ack);
    set(map_.status_homed_bit, s.homed);
  } else {
    set(map_.status_enabled_bit, s.enabled && !s.alarm);
    set(map_.status_homed_bit, s.homed);
    set(map_.status_moving_bit, moving);
    set(map_.status_alarm_bit, s.alarm);
  }
  Put(s.mapping, map_.status, word);
  Put(s.mapping, map_.alarm, s.alarm_code);
}

// Called with mutex_ held: the servo turns on (holding where it is) or off (holding, homing
// abandoned).
void SimDriverServer::SetServo(int a, bool on) {
  AxisState& s = *axes_[a];
  sim::MotorAxis& m = a == 0 ? unit_.pan() : unit_.tilt();
  if (on == s.enabled) return;
  s.enabled = on;
  if (!on) s.homing = false;
  m.SetTarget(m.angle_rad());
}

// Called with mutex_ held.
void SimDriverServer::StartHoming(int a) {
  AxisState& s = *axes_[a];
  sim::MotorAxis& m = a == 0 ? unit_.pan() : unit_.tilt();
  s.homing = true;
  s.homed = false;
  if (!s.stuck) m.SetTarget(s.home_rad);
}

// Called with mutex_ held: the stored target is executed.
void SimDriverServer::Execute(int a) {
  AxisState& s = *axes_[a];
  sim::MotorAxis& m = a == 0 ? unit_.pan() : unit_.tilt();
  s.homing = false;
  if (!s.stuck) m.SetTarget(s.stored_target_rad);
}

// Called with mutex_ held: 60B8h written. Bit 0 switches touch probe 1 on (and its edge
// counter 60D5h restarts from 0), bit 1 selects continuous capture (every edge; else the first
// event only), a rising edge of bit 4 arms it for the next positive edge and clears the stored
// flag.
void SimDriverServer::ApplyLatchControl(int a) {
  AxisState& s = *axes_[a];
  const int64_t c = map_.latch_control.DecodeCounts(Words(s.mapping, map_.latch_control));
  const int64_t rising = c & ~s.prev_latch_control;
  s.prev_latch_control = c;
  const int64_t status = map_.latch_status.DecodeCounts(Words(s.mapping, map_.latch_status));
  s.latch_continuous = (c & 0x02) != 0;
  if (!(c & 0x01)) {
    s.latch_armed = false;
    Put(s.mapping, map_.latch_status, 0);
    return;
  }
  if (rising & 0x01) {
    s.latch_count = 0;
    Put(s.mapping, map_.latch_count, 0);
  }
  if (rising & 0x10) {
    s.latch_armed = true;
    Put(s.mapping, map_.latch_status, 0x01);
  } else {
    Put(s.mapping, map_.latch_status, static_cast<double>((status & 0x02) | 0x01));
  }
}

void SimDriverServer::FireLatchInput(int64_t t_ns) {
  if (!map_.has_latch()) return;
  std::lock_guard<std::mutex> lock(mutex_);
  const int64_t t = options_.realtime ? t_ns - start_ns_ : t_ns;
  if (options_.realtime) unit_.AdvanceTo(SteadyNowNs() - start_ns_);  // never ahead of the wall clock
  double angles[2];
  if (!unit_.AnglesAt(t, &angles[0], &angles[1])) return;
  for (int a = 0; a < 2; ++a) {
    AxisState& s = *axes_[a];
    if (!s.latch_armed) continue;
    s.latch_armed = s.latch_continuous;  // first event: until re-armed
    Put(s.mapping, map_.latch_position, angles[a]);
    Put(s.mapping, map_.latch_status, 0x03);
    ++s.latch_count;
    if (map_.latch_count.present()) {
      const int64_t span = map_.latch_count.MaxCounts() - map_.latch_count.MinCounts() + 1;
      map_.latch_count.EncodeCounts(s.latch_count % span, Words(s.mapping, map_.latch_count));
    }
    ++num_latches_;
  }
}

// Called with mutex_ held, after a write request: which of the written fields it touched.
void SimDriverServer::ApplyWrites(int a, bool control, bool target, bool trigger) {
  AxisState& s = *axes_[a];
  if (target) {
    s.stored_target_rad = map_.target_position.FromCounts(
        map_.target_position.DecodeCounts(Words(s.mapping, map_.target_position)));
  }
  if (map_.target_velocity.present()) {
    s.target_velocity_rad_s = map_.target_velocity.FromCounts(
        map_.target_velocity.DecodeCounts(Words(s.mapping, map_.target_velocity)));
  }
  const int64_t c = control ? map_.control.DecodeCounts(Words(s.mapping, map_.control)) : s.prev_control;
  const int64_t rising = c & ~s.prev_control;
  switch (map_.profile) {
    case DriveProfile::kCommandValue:
      if (control) {
        if (c == map_.control_reset) {
          s.alarm = false;
          s.alarm_code = 0;
        } else if (s.alarm && (c == map_.control_enable || c == map_.control_home)) {
          // Refused while in alarm: the control word reads back disabled below.
        } else if (c == map_.control_enable) {
          SetServo(a, true);
        } else if (c == map_.control_disable) {
          SetServo(a, false);
        } else if (c == map_.control_home) {
          SetServo(a, true);
          StartHoming(a);
        }
        PutControl(a);
      }
      if (target && s.enabled) Execute(a);
      return;
    case DriveProfile::kOrientalAz: {
      if (control) {
        if (rising & map_.control_reset) {
          s.alarm = false;
          s.alarm_code = 0;
        }
        // The motor is excited unless FREE is on or an alarm is present.
        SetServo(a, !(c & map_.control_disable) && !s.alarm);
        if ((rising & map_.control_home) && s.enabled) StartHoming(a);
        s.prev_control = c;  // the driver input command reads back as written
      }
      const int64_t type = map_.mode.DecodeCounts(Words(s.mapping, map_.mode));
      const int64_t trig = map_.trigger.DecodeCounts(Words(s.mapping, map_.trigger));
      // Direct data operation (absolute positioning): started by the trigger (1 = all data)
      // or, with the trigger set to -5, by the position write itself.
      const bool start = (trigger && trig == 1) || (target && trig == -5);
      if (start && type == 1 && s.enabled) Execute(a);
      return;
    }
    case DriveProfile::kCia402: {
      if (!control) return;  // a target alone is stored; it runs on a new set-point
      Cia402State& st = s.cia;
      if (st == Cia402State::kFault) {
        if (rising & 0x80) {  // fault reset
          s.alarm = false;
          s.alarm_code = 0;
          st = Cia402State::kSwitchOnDisabled;
        }
      } else if ((c & 0x82) == 0x00 || (c & 0x86) == 0x02) {  // disable voltage / quick stop
        st = Cia402State::kSwitchOnDisabled;
      } else if ((c & 0x87) == 0x06) {  // shutdown
        st = Cia402State::kReadyToSwitchOn;
      } else if ((c & 0x8F) == 0x07) {  // switch on / disable operation
        if (st != Cia402State::kSwitchOnDisabled) st = Cia402State::kSwitchedOn;
      } else if ((c & 0x8F) == 0x0F) {  // enable operation
        if (st == Cia402State::kReadyToSwitchOn || st == Cia402State::kSwitchedOn) {
          st = Cia402State::kOperationEnabled;
        }
      }
      SetServo(a, st == Cia402State::kOperationEnabled);
      if (s.enabled && (rising & 0x10)) {
        const int64_t mode = map_.mode.DecodeCounts(Words(s.mapping, map_.mode));
        if (mode == 6) {
          StartHoming(a);
        } else if (mode == 1) {
          Execute(a);
          s.setpoint_ack = true;
        }
      }
      if (!(c & 0x10)) s.setpoint_ack = false;
      s.prev_control = c;
      return;
    }
  }
}

void SimDriverServer::Serve(int fd) {
  uint8_t query[MODBUS_TCP_MAX_ADU_LENGTH];
  modbus_set_socket(ctx_, fd);
  const int rc = modbus_receive(ctx_, query);
  if (rc <= 0) {
    if (rc == -1) {
      close(fd);
      for (AxisState* a : axes_) a->clients.erase(std::remove(a->clients.begin(), a->clients.end(), fd), a->clients.end());
    }
    return;
  }
  ++num_requests_;
  if (delayed_replies_.load() > 0) {
    --delayed_replies_;
    usleep(static_cast<useconds_t>(reply_delay_us_.load()));
  }
  const ServerFault fault = fault_.load();
  if (fault == ServerFault::kSilent) return;
  if (fault == ServerFault::kException) {
    modbus_reply_exception(ctx_, query, MODBUS_EXCEPTION_SLAVE_OR_SERVER_FAILURE);
    return;
  }
  const int header = modbus_get_header_length(ctx_);
  const int unit = query[header - 1];
  const int function = query[header];
  int a = -1;
  if (unit == options_.pan_unit) a = 0;
  if (unit == options_.tilt_unit) a = 1;
  if (a < 0) {
    modbus_reply_exception(ctx_, query, MODBUS_EXCEPTION_GATEWAY_TARGET);
    return;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (options_.realtime) unit_.AdvanceTo(SteadyNowNs() - start_ns_);
  UpdateInputs(a);
  AxisState& s = *axes_[a];
  modbus_reply(ctx_, query, rc, s.mapping);
  if (function != MODBUS_FC_WRITE_SINGLE_REGISTER && function != MODBUS_FC_WRITE_MULTIPLE_REGISTERS &&
      function != MODBUS_FC_WRITE_AND_READ_REGISTERS) {
    return;
  }
  const int first = (query[header + 1] << 8) | query[header + 2];
  const int count = function == MODBUS_FC_WRITE_SINGLE_REGISTER
                        ? 1
                        : function == MODBUS_FC_WRITE_MULTIPLE_REGISTERS
                              ? ((query[header + 3] << 8) | query[header + 4])
                              : ((query[header + 7] << 8) | query[header + 8]);
  const int wfirst = function == MODBUS_FC_WRITE_AND_READ_REGISTERS
                         ? ((query[header + 5] << 8) | query[header + 6])
                         : first;
  auto touched = [&](const RegisterField& f) {
    return f.present() && f.table == RegisterTable::kHolding && f.address < wfirst + count &&
           wfirst < f.address + f.num_words;
  };
  ApplyWrites(a, touched(map_.control), touched(map_.target_position), touched(map_.trigger));
  if (touched(map_.latch_control)) ApplyLatchControl(a);
  UpdateInputs(a);
}

void SimDriverServer::Run() {
  bool listening = true;
  while (!stop_) {
    if (reset_requested_.exchange(false)) {
      DoReset();
      listening = false;
    }
    AdvanceWall();
    const ServerFault fault = fault_.load();
    if (fault == ServerFault::kDisconnect && listening) {
      CloseAll();
      listening = false;
    } else if (fault != ServerFault::kDisconnect && !listening && SteadyNowNs() >= boot_until_ns_) {
      std::string why;
      listening = OpenListener(&why);
      if (!listening) {
        usleep(1000);
        continue;
      }
    }
    fd_set set;
    FD_ZERO(&set);
    int max_fd = -1;
    if (listen_fd_ >= 0) {
      FD_SET(listen_fd_, &set);
      max_fd = listen_fd_;
    }
    std::vector<int>& clients = axes_[0]->clients;  // all connections are kept in axis 0's list
    for (int fd : clients) {
      FD_SET(fd, &set);
      max_fd = std::max(max_fd, fd);
    }
    timeval tv{0, options_.realtime ? 500 : 2000};
    const int n = select(max_fd + 1, &set, nullptr, nullptr, &tv);
    if (n <= 0) continue;
    if (listen_fd_ >= 0 && FD_ISSET(listen_fd_, &set)) {
      const int fd = accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
      if (fd >= 0) {
        const int yes = 1;
        setsockopt(fd, IPPROTO_TCP, 1 /* TCP_NODELAY */, &yes, sizeof(yes));
        clients.push_back(fd);
      }
    }
    const std::vector<int> ready = clients;
    for (int fd : ready) {
      if (FD_ISSET(fd, &set)) Serve(fd);
    }
  }
}

}  // namespace ptm::hw

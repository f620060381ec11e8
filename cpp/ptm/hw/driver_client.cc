#include "ptm/hw/driver_client.h"

#include <modbus.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace ptm::hw {

int64_t SteadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

const char* AxisName(Axis axis) { return axis == Axis::kPan ? "pan" : "tilt"; }

const char* StatusCodeName(StatusCode code) {
  switch (code) {
    case StatusCode::kOk: return "ok";
    case StatusCode::kTimeout: return "timeout";
    case StatusCode::kConnection: return "connection";
    case StatusCode::kException: return "exception";
    case StatusCode::kOutOfRange: return "out of range";
    case StatusCode::kInvalidArgument: return "invalid argument";
    case StatusCode::kIo: return "io";
  }
  return "?";
}

bool DriverOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = name + ": " + m;
    return false;
  };
  if (protocol == Protocol::kTcp) {
    if (host.empty()) return fail("host: must not be empty for Modbus TCP");
    if (port <= 0 || port > 65535) return fail("port: must be 1..65535, got " + std::to_string(port));
  } else {
    if (serial_device.empty()) return fail("serial_device: required for Modbus RTU");
    if (baud <= 0) return fail("baud: must be > 0, got " + std::to_string(baud));
    if (parity != 'N' && parity != 'E' && parity != 'O') {
      return fail(std::string("parity: must be N, E or O, got '") + parity + "'");
    }
    if (data_bits < 5 || data_bits > 8) return fail("data_bits: must be 5..8");
    if (stop_bits != 1 && stop_bits != 2) return fail("stop_bits: must be 1 or 2");
  }
  const int max_unit = protocol == Protocol::kTcp ? 255 : 247;
  for (const auto& [n, u] : {std::pair<const char*, int>{"pan_unit", pan_unit}, {"tilt_unit", tilt_unit}}) {
    if (u < 0 || u > max_unit) {
      return fail(std::string(n) + ": must be 0.." + std::to_string(max_unit) + ", got " +
                  std::to_string(u));
    }
  }
  if (protocol == Protocol::kRtu && pan_unit == tilt_unit) {
    return fail("pan_unit and tilt_unit must differ on a shared RTU line");
  }
  if (!(response_timeout_ms > 0.0) || response_timeout_ms > 60000.0) {
    return fail("response_timeout_ms: must be in (0, 60000]");
  }
  if (retries < 0 || retries > 100) return fail("retries: must be 0..100");
  return true;
}

std::string DriverOptions::Endpoint() const {
  std::ostringstream s;
  if (protocol == Protocol::kTcp) {
    s << "tcp " << host << ":" << port;
  } else {
    s << "rtu " << serial_device << " " << baud << " " << data_bits << parity << stop_bits;
  }
  return s.str();
}

DriverClient::DriverClient(DriverOptions options, RegisterMap map)
    : options_(std::move(options)), map_(std::move(map)) {
  std::string why;
  if (!options_.Check(&why)) throw std::invalid_argument("DriverClient: " + why);
  if (!map_.Check(&why)) throw std::invalid_argument("DriverClient " + options_.name + ": register map: " + why);
  if (options_.protocol == Protocol::kTcp) {
    ctx_ = modbus_new_tcp(options_.host.c_str(), options_.port);
  } else {
    ctx_ = modbus_new_rtu(options_.serial_device.c_str(), options_.baud, options_.parity,
                          options_.data_bits, options_.stop_bits);
  }
  if (ctx_ == nullptr) {
    throw std::invalid_argument("DriverClient " + options_.name + " (" + options_.Endpoint() +
                                "): cannot create the Modbus context: " + modbus_strerror(errno));
  }
  const double t = options_.response_timeout_ms * 1e-3;
  const uint32_t sec = static_cast<uint32_t>(t);
  const uint32_t usec = static_cast<uint32_t>(std::lround((t - sec) * 1e6));
  modbus_set_response_timeout(ctx_, sec, usec);
  modbus_set_error_recovery(ctx_, MODBUS_ERROR_RECOVERY_NONE);
}

DriverClient::~DriverClient() {
  Close();
  if (ctx_) modbus_free(ctx_);
}

Status DriverClient::Connect() {
  if (connected_) return Status::Ok();
  if (modbus_connect(ctx_) == -1) {
    const int err = errno;
    return {StatusCode::kConnection, options_.name + " (" + options_.Endpoint() +
                                         "): connect failed: " + modbus_strerror(err)};
  }
  connected_ = true;
  mode_[0] = mode_[1] = -1;  // a driver may have been reset meanwhile
  targets_prepared_[0] = targets_prepared_[1] = false;
  return Status::Ok();
}

void DriverClient::Close() {
  if (connected_) modbus_close(ctx_);
  connected_ = false;
}

int DriverClient::Unit(Axis axis) const {
  return axis == Axis::kPan ? options_.pan_unit : options_.tilt_unit;
}

Status DriverClient::ErrorStatus(Axis axis, const char* what, int err) {
  ++num_failures_;
  StatusCode code = StatusCode::kIo;
  if (err == ETIMEDOUT) {
    code = StatusCode::kTimeout;
  } else if (err > MODBUS_ENOBASE && err <= MODBUS_ENOBASE + MODBUS_EXCEPTION_GATEWAY_TARGET) {
    code = StatusCode::kException;
  } else if (err == ECONNRESET || err == ECONNREFUSED || err == EPIPE || err == EBADF ||
             err == ENOTCONN || err == ECONNABORTED) {
    code = StatusCode::kConnection;
  }
  std::ostringstream s;
  s << options_.name << " (" << options_.Endpoint() << " unit " << Unit(axis) << ", "
    << AxisName(axis) << "): " << what << " failed: " << modbus_strerror(err);
  // Timeouts and broken links leave the byte stream in an unknown state: drop the link, the
  // caller reconnects.
  if (code == StatusCode::kTimeout || code == StatusCode::kConnection || code == StatusCode::kIo) {
    Close();
  }
  return {code, s.str()};
}

bool DriverClient::Resync() {
  // A late answer to the timed-out request may still arrive; over TCP a fresh connection is
  // the only way to be sure it is not taken for the answer to the retry (libmodbus would report
  // a transaction-id mismatch). Over RTU, wait one timeout for it and drop it.
  if (options_.protocol == Protocol::kTcp) {
    modbus_close(ctx_);
    if (modbus_connect(ctx_) == -1) {
      connected_ = false;
      return false;
    }
    return true;
  }
  modbus_flush(ctx_);
  return true;
}

Status DriverClient::Prepare(Axis axis) {
  if (!connected_) {
    ++num_failures_;
    return {StatusCode::kConnection, options_.name + " (" + options_.Endpoint() + ", " +
                                         AxisName(axis) + "): not connected"};
  }
  if (modbus_set_slave(ctx_, Unit(axis)) == -1) {
    return ErrorStatus(axis, "set unit id", errno);
  }
  return Status::Ok();
}

Status DriverClient::WriteField(Axis axis, const RegisterField& f, int64_t counts, const char* what) {
  if (Status s = Prepare(axis); !s.ok()) return s;
  uint16_t words[2];
  f.EncodeCounts(counts, words);
  int err = 0;
  for (int attempt = 0; attempt <= options_.retries; ++attempt) {
    ++num_requests_;
    const int rc = f.num_words == 1 ? modbus_write_register(ctx_, f.address, words[0])
                                    : modbus_write_registers(ctx_, f.address, 2, words);
    if (rc != -1) return Status::Ok();
    err = errno;
    if (err != ETIMEDOUT || !Resync()) break;
  }
  return ErrorStatus(axis, what, err);
}

namespace {
// CiA 402 controlword commands and statusword bits (CiA 402-2, device control).
constexpr int kCwShutdown = 0x06, kCwSwitchOn = 0x07, kCwEnableOperation = 0x0F;
constexpr int kCwNewSetPoint = 1 << 4, kCwChangeImmediately = 1 << 5, kCwFaultReset = 1 << 7;
constexpr int kCwHomingStart = 1 << 4;
constexpr int kModeProfilePosition = 1, kModeHoming = 6;
constexpr int kSwFault = 1 << 3, kSwTargetReached = 1 << 10;
// AZ direct data operation.
constexpr int kAzAbsolutePositioning = 1, kAzTriggerPositionUpdate = -5;
}  // namespace

Status DriverClient::ReadControl(Axis axis, int64_t* counts) {
  if (Status s = Prepare(axis); !s.ok()) return s;
  uint16_t w[2];
  if (Status s = ReadBlock(axis, RegisterTable::kHolding, map_.control.address, map_.control.num_words, w);
      !s.ok()) {
    return s;
  }
  *counts = map_.control.DecodeCounts(w);
  return Status::Ok();
}

Status DriverClient::SetEnabled(Axis axis, bool enabled) {
  if (map_.profile == DriveProfile::kCia402) {
    if (!enabled) return WriteField(axis, map_.control, kCwShutdown, "disable (shutdown)");
    for (const auto& [cw, what] : {std::pair<int, const char*>{kCwShutdown, "enable: shutdown"},
                                   {kCwSwitchOn, "enable: switch on"},
                                   {kCwEnableOperation, "enable: enable operation"}}) {
      if (Status s = WriteField(axis, map_.control, cw, what); !s.ok()) return s;
    }
    return Status::Ok();
  }
  return WriteField(axis, map_.control, enabled ? map_.control_enable : map_.control_disable,
                    enabled ? "enable" : "disable");
}

Status DriverClient::Home(Axis axis) {
  const int a = static_cast<int>(axis);
  switch (map_.profile) {
    case DriveProfile::kCommandValue:
      return WriteField(axis, map_.control, map_.control_home, "home");
    case DriveProfile::kOrientalAz:
      // ZHOME starts on its rising edge; the input is released at once, the motor stays excited.
      if (Status s = WriteField(axis, map_.control, map_.control_home, "home (ZHOME on)"); !s.ok()) return s;
      return WriteField(axis, map_.control, map_.control_enable, "home (ZHOME off)");
    case DriveProfile::kCia402:
      if (Status s = WriteField(axis, map_.mode, kModeHoming, "home: modes of operation"); !s.ok()) return s;
      mode_[a] = kModeHoming;
      // Bit 4 stays high: in homing mode its falling edge would interrupt the homing.
      return Cia402Start(axis, kCwHomingStart, true, false, "homing start");
  }
  return Status::Ok();
}

Status DriverClient::ArmLatch(Axis axis, bool continuous) {
  if (!map_.has_latch()) {
    return {StatusCode::kInvalidArgument, options_.name + ": the register map has no position latch"};
  }
  // 60B8h: bit 0 touch probe 1 on, bit 1 first event (0) or continuous (1), bit 4 sample on the
  // positive edge. Probe off first: the rising edge of bit 0 restarts the edge counter, and that
  // of bit 4 re-arms a probe that has already captured.
  if (Status s = WriteField(axis, map_.latch_control, 0x00, "latch: off"); !s.ok()) return s;
  return WriteField(axis, map_.latch_control, continuous ? 0x13 : 0x11,
                    "latch: arm on the rising edge");
}

Status DriverClient::ReadLatch(Axis axis, LatchReading* latch) {
  if (!map_.has_latch()) {
    return {StatusCode::kInvalidArgument, options_.name + ": the register map has no position latch"};
  }
  if (Status s = Prepare(axis); !s.ok()) return s;
  const RegisterField& st = map_.latch_status;
  const RegisterField& pos = map_.latch_position;
  const RegisterField& cnt = map_.latch_count;
  std::vector<const RegisterField*> fields = {&st, &pos};
  if (cnt.present()) fields.push_back(&cnt);
  uint16_t block[MODBUS_MAX_READ_REGISTERS], words[3][2] = {};
  const uint16_t* w[3] = {nullptr, nullptr, nullptr};
  int first = INT32_MAX, last = -1;
  bool one_table = true;
  for (const RegisterField* f : fields) {
    first = std::min(first, f->address);
    last = std::max(last, f->address + f->num_words - 1);
    one_table = one_table && f->table == st.table;
  }
  const int64_t t0 = SteadyNowNs();
  if (one_table && last - first + 1 <= MODBUS_MAX_READ_REGISTERS) {
    if (Status s = ReadBlock(axis, st.table, first, last - first + 1, block); !s.ok()) return s;
    for (size_t i = 0; i < fields.size(); ++i) w[i] = block + (fields[i]->address - first);
  } else {
    for (size_t i = 0; i < fields.size(); ++i) {
      const RegisterField& f = *fields[i];
      if (Status s = ReadBlock(axis, f.table, f.address, f.num_words, words[i]); !s.ok()) return s;
      w[i] = words[i];
    }
  }
  const int64_t t1 = SteadyNowNs();
  *latch = LatchReading{};
  latch->request_start_ns = t0;
  latch->request_end_ns = t1;
  latch->host_timestamp_ns = t0 + (t1 - t0) / 2;
  latch->stored = (st.DecodeCounts(w[0]) & 0x02) != 0;  // 60B9h bit 1: positive edge value stored
  latch->position_counts = pos.DecodeCounts(w[1]);
  latch->position_rad = pos.FromCounts(latch->position_counts);
  if (cnt.present()) {
    latch->has_count = true;
    latch->count = cnt.DecodeCounts(w[2]);
  }
  return Status::Ok();
}

Status DriverClient::ResetAlarm(Axis axis) {
  switch (map_.profile) {
    case DriveProfile::kCommandValue:
      if (map_.control_reset < 0) {
        return {StatusCode::kInvalidArgument, options_.name + ": the register map has no alarm reset"};
      }
      return WriteField(axis, map_.control, map_.control_reset, "alarm reset");
    case DriveProfile::kOrientalAz: {
      // ALM-RST acts on its rising edge; the other inputs (FREE) keep their state.
      int64_t cw;
      if (Status s = ReadControl(axis, &cw); !s.ok()) return s;
      if (Status s = WriteField(axis, map_.control, cw | map_.control_reset, "alarm reset (ALM-RST on)"); !s.ok()) {
        return s;
      }
      return WriteField(axis, map_.control, cw & ~static_cast<int64_t>(map_.control_reset),
                        "alarm reset (ALM-RST off)");
    }
    case DriveProfile::kCia402:
      // Fault reset on the rising edge of bit 7: fault -> switch on disabled.
      if (Status s = WriteField(axis, map_.control, kCwFaultReset, "fault reset"); !s.ok()) return s;
      return WriteField(axis, map_.control, 0, "fault reset (release)");
  }
  return Status::Ok();
}

Status DriverClient::PrepareTargets(Axis axis) {
  const int a = static_cast<int>(axis);
  if (map_.profile == DriveProfile::kOrientalAz && !targets_prepared_[a]) {
    // Direct data operation: absolute positioning, started by each write of the position.
    if (Status s = WriteField(axis, map_.mode, kAzAbsolutePositioning, "direct data operation type"); !s.ok()) {
      return s;
    }
    if (Status s = WriteField(axis, map_.trigger, kAzTriggerPositionUpdate, "direct data trigger"); !s.ok()) {
      return s;
    }
    targets_prepared_[a] = true;
  }
  if (map_.profile == DriveProfile::kCia402 && mode_[a] != kModeProfilePosition) {
    if (Status s = WriteField(axis, map_.mode, kModeProfilePosition, "modes of operation"); !s.ok()) return s;
    mode_[a] = kModeProfilePosition;
  }
  return Status::Ok();
}

Status DriverClient::WriteTarget(Axis axis, double position_rad) {
  int64_t c;
  if (!(position_rad >= map_.min_position_rad && position_rad <= map_.max_position_rad) ||
      !map_.target_position.ToCounts(position_rad, &c)) {
    std::ostringstream s;
    s << options_.name << " (" << AxisName(axis) << "): target position " << position_rad
      << " rad is outside [" << map_.min_position_rad << ", " << map_.max_position_rad
      << "] or does not fit target_position";
    return {StatusCode::kOutOfRange, s.str()};
  }
  if (Status s = PrepareTargets(axis); !s.ok()) return s;
  if (Status s = WriteField(axis, map_.target_position, c, "write target position"); !s.ok()) return s;
  if (map_.profile != DriveProfile::kCia402) return Status::Ok();
  // CiA 402 profile position: the set-point is taken on the rising edge of bit 4, only while
  // operation is enabled. The controlword is read back rather than remembered, so a drive
  // disabled by someone else is not re-enabled by a target (the target is stored).
  return Cia402Start(axis, kCwNewSetPoint | kCwChangeImmediately, false, true, "new set-point");
}

Status DriverClient::Cia402Start(Axis axis, int bits, bool enable, bool release, const char* what) {
  int64_t cw;
  if (Status s = ReadControl(axis, &cw); !s.ok()) return s;
  if ((cw & 0x8F) != kCwEnableOperation) {
    if (!enable) return Status::Ok();
    if (Status s = SetEnabled(axis, true); !s.ok()) return s;
    cw = kCwEnableOperation;
  }
  // Bit 4 low first (it may still be high from the last start), then the rising edge, then
  // (if `release`) low again.
  const int64_t base = (cw & ~static_cast<int64_t>(kCwNewSetPoint | kCwChangeImmediately)) |
                       (bits & ~kCwNewSetPoint);
  if ((cw & kCwNewSetPoint) != 0) {
    if (Status s = WriteField(axis, map_.control, base, what); !s.ok()) return s;
  }
  if (Status s = WriteField(axis, map_.control, base | kCwNewSetPoint, what); !s.ok()) return s;
  return release ? WriteField(axis, map_.control, base, what) : Status::Ok();
}

Status DriverClient::WriteTargetVelocity(Axis axis, double velocity_rad_s) {
  if (!map_.target_velocity.present()) {
    return {StatusCode::kInvalidArgument,
            options_.name + ": the register map has no target_velocity"};
  }
  int64_t c;
  if (!map_.target_velocity.ToCounts(velocity_rad_s, &c)) {
    std::ostringstream s;
    s << options_.name << " (" << AxisName(axis) << "): target velocity " << velocity_rad_s
      << " rad/s does not fit target_velocity";
    return {StatusCode::kOutOfRange, s.str()};
  }
  return WriteField(axis, map_.target_velocity, c, "write target velocity");
}

Status DriverClient::ReadBlock(Axis axis, RegisterTable table, int first, int count, uint16_t* dest) {
  int err = 0;
  for (int attempt = 0; attempt <= options_.retries; ++attempt) {
    ++num_requests_;
    const int rc = table == RegisterTable::kHolding
                       ? modbus_read_registers(ctx_, first, count, dest)
                       : modbus_read_input_registers(ctx_, first, count, dest);
    if (rc == count) return Status::Ok();
    err = rc == -1 ? errno : EMBBADDATA;
    if (err != ETIMEDOUT || !Resync()) break;
  }
  return ErrorStatus(axis, table == RegisterTable::kHolding ? "read holding registers"
                                                              : "read input registers",
                     err);
}

Status DriverClient::ReadAxis(Axis axis, AxisReading* r) {
  if (Status s = Prepare(axis); !s.ok()) return s;
  const RegisterField* fields[] = {&map_.actual_position, &map_.actual_velocity, &map_.status,
                                   &map_.alarm, &map_.timestamp};
  // Clusters of fields, per table, each readable in one request; words[t][address] kept in a
  // sparse buffer indexed by address.
  struct Block {
    RegisterTable table;
    int first, last;
  };
  std::vector<const RegisterField*> sorted;
  for (const RegisterField* f : fields) {
    if (f->present()) sorted.push_back(f);
  }
  std::sort(sorted.begin(), sorted.end(), [](const RegisterField* a, const RegisterField* b) {
    return a->table != b->table ? a->table < b->table : a->address < b->address;
  });
  std::vector<Block> blocks;
  for (const RegisterField* f : sorted) {
    const int last = f->address + f->num_words - 1;
    if (!blocks.empty() && blocks.back().table == f->table &&
        last - blocks.back().first + 1 <= MODBUS_MAX_READ_REGISTERS) {
      blocks.back().last = std::max(blocks.back().last, last);
    } else {
      blocks.push_back({f->table, f->address, last});
    }
  }
  uint16_t buffer[5][MODBUS_MAX_READ_REGISTERS];
  const int64_t t0 = SteadyNowNs();
  for (size_t b = 0; b < blocks.size(); ++b) {
    if (Status s = ReadBlock(axis, blocks[b].table, blocks[b].first, blocks[b].last - blocks[b].first + 1,
                             buffer[b]);
        !s.ok()) {
      return s;
    }
  }
  const int64_t t1 = SteadyNowNs();
  auto words = [&](const RegisterField& f) -> const uint16_t* {
    for (size_t b = 0; b < blocks.size(); ++b) {
      if (blocks[b].table == f.table && f.address >= blocks[b].first && f.address <= blocks[b].last) {
        return &buffer[b][f.address - blocks[b].first];
      }
    }
    return nullptr;  // not reached: every present field is in a block
  };
  *r = AxisReading{};
  r->host_timestamp_ns = t0 + (t1 - t0) / 2;
  r->request_duration_ns = t1 - t0;
  r->position_counts = map_.actual_position.DecodeCounts(words(map_.actual_position));
  r->position_rad = map_.actual_position.FromCounts(r->position_counts);
  if (map_.actual_velocity.present()) {
    r->has_velocity = true;
    r->velocity_rad_s = map_.actual_velocity.FromCounts(map_.actual_velocity.DecodeCounts(words(map_.actual_velocity)));
  }
  if (map_.timestamp.present()) {
    r->has_driver_timestamp = true;
    r->driver_timestamp_ns = static_cast<int64_t>(
        std::llround(map_.timestamp.FromCounts(map_.timestamp.DecodeCounts(words(map_.timestamp)))));
  }
  r->status_word = -1;
  if (map_.status.present()) {
    const int w = static_cast<int>(map_.status.DecodeCounts(words(map_.status)) & 0xFFFF);
    r->status_word = w;
    auto bit = [w](int b) { return b >= 0 && ((w >> b) & 1) != 0; };
    r->homed = bit(map_.status_homed_bit);
    if (map_.profile == DriveProfile::kCia402) {
      r->enabled = (w & 0x6F) == 0x27;  // operation enabled
      r->alarm = (w & kSwFault) != 0;
      r->moving = r->enabled && (w & kSwTargetReached) == 0;
    } else {
      r->enabled = bit(map_.status_enabled_bit);
      r->moving = bit(map_.status_moving_bit);
      r->alarm = bit(map_.status_alarm_bit);
    }
  }
  if (map_.alarm.present()) {
    r->alarm_code = static_cast<int>(map_.alarm.DecodeCounts(words(map_.alarm)));
    r->alarm = r->alarm || r->alarm_code != 0;
  }
  if (!(r->position_rad >= map_.min_position_rad && r->position_rad <= map_.max_position_rad)) {
    ++num_failures_;
    std::ostringstream s;
    s << options_.name << " (" << options_.Endpoint() << " unit " << Unit(axis) << ", "
      << AxisName(axis) << "): actual position " << r->position_rad << " rad ("
      << r->position_counts << " counts) is outside the plausible range ["
      << map_.min_position_rad << ", " << map_.max_position_rad << "]";
    return {StatusCode::kOutOfRange, s.str()};
  }
  return Status::Ok();
}

}  // namespace ptm::hw

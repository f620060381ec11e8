#include "ptm/hw/driver_client.h"

#include <modbus.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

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

Status DriverClient::SetEnabled(Axis axis, bool enabled) {
  return WriteField(axis, map_.control, enabled ? map_.control_enable : map_.control_disable,
                    enabled ? "enable" : "disable");
}

Status DriverClient::Home(Axis axis) {
  return WriteField(axis, map_.control, map_.control_home, "home");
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
  return WriteField(axis, map_.target_position, c, "write target position");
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
  // Words of both tables indexed by address - first.
  uint16_t block[2][MODBUS_MAX_READ_REGISTERS];
  int first[2] = {65536, 65536}, last[2] = {-1, -1};
  for (const RegisterField* f : fields) {
    if (!f->present()) continue;
    const int t = static_cast<int>(f->table);
    first[t] = std::min(first[t], f->address);
    last[t] = std::max(last[t], f->address + f->num_words - 1);
  }
  const int64_t t0 = SteadyNowNs();
  for (int t = 0; t < 2; ++t) {
    if (last[t] < 0) continue;
    const int count = last[t] - first[t] + 1;
    if (count > MODBUS_MAX_READ_REGISTERS) {
      return {StatusCode::kInvalidArgument,
              options_.name + ": register map read fields span " + std::to_string(count) +
                  " registers, more than one request can read (125)"};
    }
    if (Status s = ReadBlock(axis, static_cast<RegisterTable>(t), first[t], count, block[t]); !s.ok()) {
      return s;
    }
  }
  const int64_t t1 = SteadyNowNs();
  auto words = [&](const RegisterField& f) {
    return &block[static_cast<int>(f.table)][f.address - first[static_cast<int>(f.table)]];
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
    r->enabled = bit(map_.status_enabled_bit);
    r->homed = bit(map_.status_homed_bit);
    r->moving = bit(map_.status_moving_bit);
    r->alarm = bit(map_.status_alarm_bit);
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

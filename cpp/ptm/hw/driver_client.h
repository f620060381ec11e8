// A Modbus client for one pan-tilt motor driver (two axes, one unit id each), over Modbus TCP
// or RTU on a serial line through the same libmodbus code path (modbus_new_tcp /
// modbus_new_rtu; everything after the context is created is shared).
//
// Every call returns a Status built from modbus_strerror(errno) naming the driver, the axis and
// the operation; nothing throws after construction. A request that times out is retried
// `retries` times, over TCP on a fresh connection (a late answer must not be taken for the
// answer to the retry), over RTU after flushing the line; reconnection with back-off after a
// failure is the caller's policy (HeadLink).
//
// Reads take one request per axis and table: the fields of a table (status, alarm, position,
// velocity, driver clock) are read as the one contiguous block that spans them, so the position
// and the clock that stamps it are latched together; fields further apart than one request can
// read (125 registers, e.g. a CiA 402 drive's statusword and position) take one request per
// cluster.
//
// The command protocol is the map's profile (register_map.h): one control value per command,
// Oriental Motor AZ (NET-IN bits, direct data operation) or the CiA 402 state machine. The host timestamp of a reading is the
// steady-clock midpoint of the request (send to answer), in ns.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "ptm/hw/register_map.h"

typedef struct _modbus modbus_t;

namespace ptm::hw {

enum class Protocol { kTcp, kRtu };

// The driver's position latch (register_map.h): the encoder value captured on its input's edge.
struct LatchReading {
  bool stored = false;  // a value was captured since the latch was armed
  int64_t position_counts = 0;
  double position_rad = 0.0;
  bool has_count = false;  // the map has latch_count
  int64_t count = 0;       // edges captured since the probe was switched on (wraps with the field)
  int64_t host_timestamp_ns = 0;  // midpoint of the read request
  int64_t request_start_ns = 0, request_end_ns = 0;  // steady clock, the read's send and answer
};
enum class Axis { kPan = 0, kTilt = 1 };
const char* AxisName(Axis axis);

enum class StatusCode {
  kOk,
  kTimeout,         // no answer within the response timeout
  kConnection,      // not connected, refused, reset or closed by the peer
  kException,       // the driver answered with a Modbus exception
  kOutOfRange,      // a value outside the map's plausible range, or one that does not fit
  kInvalidArgument,
  kIo,              // any other libmodbus / OS error
};
const char* StatusCodeName(StatusCode code);

struct Status {
  StatusCode code = StatusCode::kOk;
  std::string message;  // empty when ok
  bool ok() const { return code == StatusCode::kOk; }
  static Status Ok() { return {}; }
};

struct DriverOptions {
  // Transport.
  Protocol protocol = Protocol::kTcp;
  // Modbus TCP server address and port.
  std::string host = "127.0.0.1";
  int port = 502;
  // Modbus RTU serial device (e.g. /dev/ttyUSB0), baud rate, parity 'N' 'E' 'O', data and stop bits.
  std::string serial_device;
  int baud = 115200;
  char parity = 'N';
  int data_bits = 8;
  int stop_bits = 1;
  // Modbus unit (slave) ids of the two axes, 1..247 (0..255 over TCP).
  int pan_unit = 1;
  int tilt_unit = 2;
  // Time to wait for an answer, ms.
  double response_timeout_ms = 20.0;
  // Extra attempts of a request that timed out (0 = none).
  int retries = 1;
  // Name used in messages (e.g. the camera id).
  std::string name = "driver";

  bool Check(std::string* why = nullptr) const;
  std::string Endpoint() const;  // "tcp 127.0.0.1:5020" / "rtu /dev/ttyUSB0 115200 8N1"
};

// One reading of one axis.
struct AxisReading {
  int64_t host_timestamp_ns = 0;     // steady clock, midpoint of the request
  int64_t request_duration_ns = 0;   // send to answer
  bool has_driver_timestamp = false;
  int64_t driver_timestamp_ns = 0;   // the driver's clock, if the map has one (wraps with it)
  int64_t position_counts = 0;
  double position_rad = 0.0;
  bool has_velocity = false;
  double velocity_rad_s = 0.0;
  int status_word = 0;  // -1 when the map has no status
  int alarm_code = 0;
  bool enabled = false, homed = false, moving = false, alarm = false;
};

class DriverClient {
 public:
  DriverClient(DriverOptions options, RegisterMap map);  // throws std::invalid_argument
  ~DriverClient();
  DriverClient(const DriverClient&) = delete;
  DriverClient& operator=(const DriverClient&) = delete;

  const DriverOptions& options() const { return options_; }
  const RegisterMap& map() const { return map_; }

  Status Connect();
  void Close();
  bool connected() const { return connected_; }

  Status SetEnabled(Axis axis, bool enabled);
  Status Home(Axis axis);
  Status WriteTarget(Axis axis, double position_rad);
  Status WriteTargetVelocity(Axis axis, double velocity_rad_s);
  // Position latch (map.has_latch()): arms it for the next rising edge of the input (CiA 402
  // touch probe 1, first event; arming again re-arms; `continuous`: every edge overwrites the
  // value and counts, no re-arming), and reads it (status, position and the edge counter in one
  // request when they are within one block). kInvalidArgument without a latch.
  Status ArmLatch(Axis axis, bool continuous = false);
  Status ReadLatch(Axis axis, LatchReading* latch);
  // Resets an alarm (a fault) whose cause is gone; the servo stays off until enabled again.
  // kInvalidArgument if the map has no reset command.
  Status ResetAlarm(Axis axis);
  // Reads position, velocity, status, alarm and the driver clock of one axis. A position outside
  // [min_position_rad, max_position_rad] returns kOutOfRange (reading still filled in).
  Status ReadAxis(Axis axis, AxisReading* reading);

  // Requests sent and failed since construction.
  int64_t num_requests() const { return num_requests_; }
  int64_t num_failures() const { return num_failures_; }

 private:
  int Unit(Axis axis) const;
  Status WriteField(Axis axis, const RegisterField& field, int64_t counts, const char* what);
  Status ErrorStatus(Axis axis, const char* what, int err);
  Status Prepare(Axis axis);
  bool Resync();  // after a timeout, before a retry
  Status ReadBlock(Axis axis, RegisterTable table, int first, int count, uint16_t* dest);
  Status ReadControl(Axis axis, int64_t* counts);
  Status PrepareTargets(Axis axis);
  // CiA 402: a rising edge of controlword bit 4 with `bits`, while operation is enabled
  // (enabling first if `enable`, else doing nothing when it is not), bit 4 low again after if
  // `release`.
  Status Cia402Start(Axis axis, int bits, bool enable, bool release, const char* what);  // AZ: operation type and trigger; CiA 402: profile position

  // Per axis, since Connect: the operating mode written (-1 = not yet), AZ direct data set up.
  int mode_[2] = {-1, -1};
  bool targets_prepared_[2] = {false, false};

  DriverOptions options_;
  RegisterMap map_;
  modbus_t* ctx_ = nullptr;
  bool connected_ = false;
  int64_t num_requests_ = 0, num_failures_ = 0;
};

// Steady-clock now, ns.
int64_t SteadyNowNs();

}  // namespace ptm::hw

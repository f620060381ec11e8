// A simulated pan-tilt motor driver: the simulated studio's motor model (ptm::sim::PanTiltUnit,
// a PID-controlled direct-drive axis with a quantising encoder) behind a real libmodbus TCP
// server on 127.0.0.1, one port per driver, one unit id per axis, implementing a RegisterMap.
// The pipeline talks to it exactly as to a real driver (DriverClient / HeadLink).
//
// Its own thread serves requests and, in real-time mode, advances the motors to the wall clock
// at least every 0.5 ms (>= 2 kHz; the motors' PID itself ticks at its control_rate_hz in exact
// simulated time). In lock-step mode (realtime = false) the motors advance only through
// AdvanceTo(t_ns), so a closed-loop simulation through Modbus is deterministic and runs as fast
// as the link allows.
//
// The driver speaks the map's profile (register_map.h): the example command values, Oriental
// Motor AZ (NET-IN bits with ZHOME / ALM-RST on rising edges, direct data operation, NET-OUT
// status bits READY / HOME-END / MOVE / ALM-A, present alarm) or CiA 402 (the power state
// machine switch on disabled -> ready to switch on -> switched on -> operation enabled, fault
// and fault reset, profile position with the new set-point handshake, homing mode 6 setting the
// map's homed bit and statusword bit 12).
//
// Driver semantics (what a real servo driver does): writing control_enable turns the servo on
// (it holds where it is), control_disable turns it off (the axis coasts: the model then keeps its
// last target, i.e. holds, as a braked direct drive would), control_home turns it on and moves to
// home_rad, then sets the homed bit. Targets written while the servo is off are stored, not
// executed. The status word reports enabled / homed / moving / alarm.
//
// Fault injection (tests): stop answering (requests are read and dropped), answer every request
// with exception 0x04 (server failure), drop every connection and refuse new ones, report an
// actual position outside the map's plausible range; and answer late (DelayReplies). Driver
// faults, as a real driver shows them: a reset (Reset: connections dropped, clock restarted from
// 0, servos off), an axis alarm (SetAlarm: servo off, alarm bit and code, enable refused until
// ClearAlarm), a stuck axis (SetStuck: servo on, the axis does not move).
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

#include "ptm/hw/driver_client.h"
#include "ptm/hw/register_map.h"
#include "ptm/sim/motor.h"

namespace ptm::hw {

enum class ServerFault { kNone, kSilent, kException, kDisconnect, kOutOfRange };
// CiA 402 power states the simulated drive goes through (not ready / fault reaction are
// instantaneous here).
enum class Cia402State { kSwitchOnDisabled, kReadyToSwitchOn, kSwitchedOn, kOperationEnabled, kFault };
const char* ServerFaultName(ServerFault fault);

struct SimDriverServerOptions {
  // Listen address (loopback only) and port; 0 picks a free port (see SimDriverServer::port()).
  std::string host = "127.0.0.1";
  int port = 0;
  // Unit ids of the two axes.
  int pan_unit = 1;
  int tilt_unit = 2;
  // Motor models of the two axes.
  sim::MotorAxisOptions pan_motor;
  sim::MotorAxisOptions tilt_motor;
  // Initial angles and the homing position, rad.
  double initial_pan_rad = 0.0;
  double initial_tilt_rad = 0.0;
  double home_pan_rad = 0.0;
  double home_tilt_rad = 0.0;
  // Servo on at start.
  bool start_enabled = false;
  // Advance the motors with the wall clock (true) or only through AdvanceTo (false).
  bool realtime = true;

  bool Check(std::string* why = nullptr) const;
};

class SimDriverServer {
 public:
  SimDriverServer(SimDriverServerOptions options, RegisterMap map);  // throws std::invalid_argument
  ~SimDriverServer();
  SimDriverServer(const SimDriverServer&) = delete;
  SimDriverServer& operator=(const SimDriverServer&) = delete;

  // Binds, listens and starts the server thread.
  Status Start();
  // Stops the thread and closes every socket (idempotent).
  void Stop();
  bool running() const { return running_; }
  // The bound port (valid after Start).
  int port() const { return port_; }

  void SetFault(ServerFault fault);
  // Answers the next `count` requests `delay_ms` late (a slow or congested driver; the server
  // thread sleeps, so nothing else is served meanwhile).
  void DelayReplies(int count, double delay_ms);
  ServerFault fault() const { return fault_.load(); }

  // The driver resets (a power cycle, a watchdog): it drops every connection, refuses new ones
  // for boot_ms, restarts its clock from 0 and comes back with both servos off and not homed,
  // the axes at rest where they were, alarms cleared. Returns once the reset is done.
  void Reset(double boot_ms = 0.0);
  // An alarm on one axis with the driver's code (1..65535): the servo turns off, the status
  // word's alarm bit and the alarm register report it, enable and home are refused.
  void SetAlarm(Axis axis, int code);  // throws std::invalid_argument on a bad code
  // Clears the alarm; the servo stays off until it is enabled again, as on a real driver.
  void ClearAlarm(Axis axis);
  // The axis no longer moves (a jam, a load beyond the drive's torque) while the driver answers
  // and reports its servo on: it holds where it is and stores the targets written; released, it
  // goes to the last one.
  void SetStuck(Axis axis, bool stuck);
  // The digital input of both axes' position latch sees a rising edge at steady-clock time
  // t_ns (real-time mode; simulated time in lock-step): each armed latch captures the true angle
  // then (quantised to the map's counts), counts the edge (latch_count) and, in first-event
  // mode, disarms. The simulated camera's trigger (strobe) at its exposure.
  void FireLatchInput(int64_t t_ns);
  int64_t num_latches() const { return num_latches_.load(); }
  int alarm_code(Axis axis) const;
  bool stuck(Axis axis) const;
  int64_t num_resets() const { return num_resets_.load(); }

  // Real-time mode: advances the motors to the wall clock now, whatever the server thread's
  // schedule (a renderer reading the true angles needs them at this instant).
  void AdvanceToNow() { AdvanceWall(); }
  // The true angles at a past steady-clock time (real-time mode; simulated time in lock-step
  // mode), exact although the motors may have advanced past it: a late renderer draws the pose at
  // the exposure time. False (NaN) if t_ns is older than kTrueAngleHistoryNs or still ahead.
  bool TrueAnglesAt(int64_t t_ns, double* pan_rad, double* tilt_rad);
  static constexpr int64_t kTrueAngleHistoryNs = 1'000'000'000;
  // Lock-step mode: advances both motors to simulated time t_ns (no-op if already past).
  void AdvanceTo(int64_t t_ns);
  // Simulated time of the motors, ns since Start (real-time mode) or as advanced.
  int64_t now_ns() const;
  // True (unquantised) state of the motors, for tests and ground truth.
  sim::PanTiltReading ReadEncoders() const;
  double true_angle_rad(Axis axis) const;
  double target_rad(Axis axis) const;
  bool enabled(Axis axis) const;
  int64_t num_requests() const { return num_requests_.load(); }

 private:
  struct AxisState;
  void Run();
  bool OpenListener(std::string* why);
  void CloseAll();
  void Serve(int fd);
  void UpdateInputs(int axis);  // motor -> registers
  void ApplyWrites(int axis, bool control, bool target, bool trigger);  // registers -> motor
  void PutControl(int axis);
  void SetServo(int axis, bool on);
  void StartHoming(int axis);
  void Execute(int axis);
  void ApplyLatchControl(int axis);
  void AdvanceWall();
  void DoReset();  // on the server thread (or with it stopped)

  SimDriverServerOptions options_;
  RegisterMap map_;
  mutable std::mutex mutex_;  // guards the unit, the register mappings, the axis states
  sim::PanTiltUnit unit_;
  AxisState* axes_[2] = {nullptr, nullptr};
  modbus_t* ctx_ = nullptr;
  int listen_fd_ = -1;
  int port_ = 0;
  std::thread thread_;
  std::atomic<bool> running_{false}, stop_{false};
  std::atomic<ServerFault> fault_{ServerFault::kNone};
  std::atomic<int64_t> num_requests_{0};
  std::atomic<int64_t> num_latches_{0};
  std::atomic<int> delayed_replies_{0};
  std::atomic<int64_t> reply_delay_us_{0};
  int64_t start_ns_ = 0;  // steady clock at the motors' time 0 (guarded by mutex_)
  std::atomic<bool> reset_requested_{false};
  std::atomic<int64_t> reset_boot_ns_{0}, num_resets_{0};
  int64_t boot_until_ns_ = 0;  // server thread: no listener before this steady time
};

}  // namespace ptm::hw

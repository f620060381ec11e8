// Pan-tilt heads over Modbus: one hw::HeadLink per camera, each polled by its own hardware thread
// (hw::HeadPoller runs one per link), so encoder samples carry host timestamps independent of
// the frames, and the pipeline takes each head's angle at the exposure time by interpolation.
// For the simulated studio each link talks to a real libmodbus TCP server on 127.0.0.1
// (hw::SimDriverServer) running the motor model in real time; the renderer reads the true angles
// from those servers, so what the cameras see and what the encoders report come from the same
// motors.
//
// Heads whose register map has a position latch with an edge counter (hw::HeadLink) give the
// pipeline their pose at each exposure from it: RequestLatch wakes each link's thread to read
// its latch for the frame just delivered, Latched returns it. The simulated cameras' trigger
// (Strobe, at each exposure) fires the simulated drivers' latch input and, as a host that
// triggers its cameras can, asks for the latch read at once, so that it overlaps the exposure
// and the image's readout instead of following them.
#pragma once

#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "ptm/hw/head_link.h"
#include "ptm/hw/head_poller.h"
#include "ptm/hw/sim_driver_server.h"
#include "ptm/sim/motor.h"
#include "ptm/studio/sources.h"

namespace ptm::studio {

struct ModbusHeadsOptions {
  // Encoder polling rate of the hardware thread, Hz.
  double poll_rate_hz = 500.0;
  // Response timeout of one Modbus request, ms.
  double response_timeout_ms = 20.0;
};

// Faults a simulated driver can be given (testing, demos; --fault-driver).
enum class DriverFault { kSilent, kDisconnect, kReset, kDisable, kAlarm, kException };
// "silent", "disconnect", "reset", "disable", "alarm", "exception".
bool ParseDriverFault(const std::string& kind, DriverFault* fault);

class ModbusHeads : public HeadSystem {
 public:
  // Real drivers: one DriverOptions and one register map per camera (the studio YAML's driver
  // blocks and the maps they name).
  ModbusHeads(std::vector<std::string> camera_ids, std::vector<hw::DriverOptions> drivers,
              std::vector<hw::RegisterMap> maps, std::vector<Camera> cameras,
              ModbusHeadsOptions options);
  // Simulated drivers: starts one SimDriverServer per camera on a free loopback port, each
  // speaking that camera's register map (empty: RegisterMap::Default() for all).
  static std::unique_ptr<ModbusHeads> Simulated(std::vector<std::string> camera_ids,
                                                std::vector<sim::MotorPair> motors,
                                                std::vector<Eigen::Vector2d> home,
                                                std::vector<Camera> cameras,
                                                ModbusHeadsOptions options, std::string* why,
                                                std::vector<hw::RegisterMap> maps = {});
  ~ModbusHeads() override;

  // Connects (first poll) and starts the hardware thread.
  void Start();

  int num_heads() const override { return static_cast<int>(links_.size()); }
  void DrainSamples(int c, std::vector<EncoderSampleRecord>* out) override;
  void Command(int c, double pan_rad, double tilt_rad) override;
  std::string State(int c) const override;
  // The link is up (HeadLink state ok): the driver answers.
  bool Responsive(int c) const override;
  // The link is up and the driver is enabled without alarm (HeadLink::Drive()).
  bool Aimable(int c) const override;
  bool Latches(int c) const override { return links_.at(c)->latch_active(); }
  void RequestLatch(int64_t frame_index, int64_t exposure_ns, int64_t period_ns) override;
  LatchedPose Latched(int c, int64_t frame_index, double* pan_rad, double* tilt_rad) override;
  void WaitForLatch(int64_t timeout_ns) override;
  // Simulated drivers only: frame `frame_index`'s trigger at steady-clock t_ns fires every
  // driver's latch input (hw::SimDriverServer::FireLatchInput), then RequestLatch.
  void Strobe(int64_t frame_index, int64_t t_ns, int64_t period_ns);
  int64_t fault_count() const override;
  void Shutdown() override;

  // Simulated drivers only: begins or ends a fault of head c's driver. silent / disconnect /
  // exception: SimDriverServer::SetFault while it lasts; reset: a reset with a boot time of
  // duration_ms (it ends by itself); disable: a second Modbus client turns the servos off, and at
  // the end the link is asked to re-enable; alarm: a tilt alarm, cleared at the end, then
  // re-enabled. False with *why if not possible.
  bool InjectFault(int c, DriverFault fault, bool begin, double duration_ms, std::string* why);

  // Simulated drivers only: the motors' true angles now.
  bool TrueAngles(int c, double* pan_rad, double* tilt_rad) const;
  // ... at steady-clock time t_ns, even if the motors have run past it (what the renderer uses:
  // the pose at the exposure time, however late the render).
  bool TrueAnglesAt(int c, int64_t t_ns, double* pan_rad, double* tilt_rad) const;
  hw::SimDriverServer* server(int c) { return c < static_cast<int>(servers_.size()) ? servers_[c].get() : nullptr; }
  hw::HeadLink* link(int c) { return links_.at(c).get(); }

 private:
  ModbusHeads() = default;
  std::vector<std::unique_ptr<hw::SimDriverServer>> servers_;
  std::vector<std::unique_ptr<hw::HeadLink>> links_;
  // Its one thread per link: a driver that stops answering blocks only its own polls.
  std::unique_ptr<hw::HeadPoller> poller_;
  std::vector<int64_t> drained_until_;
  // Latch outcomes in (HeadLink::SetLatchCallback), for WaitForLatch.
  std::mutex latch_mu_;
  std::condition_variable latch_cv_;
  uint64_t latch_seq_ = 0;
  void WireLatchCallbacks();
  std::mutex mu_;
  bool shut_down_ = false;
};

}  // namespace ptm::studio

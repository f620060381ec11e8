// The real drivers' register maps (Oriental Motor AZ, CiA 402 as mapped by Lexium 32) end to
// end: DriverClient against SimDriverServer speaking the same map over libmodbus TCP on
// 127.0.0.1, through enable, move, read position, alarm and reset, homing.
#include <gtest/gtest.h>
#include <modbus.h>

#include <cmath>
#include <string>

#include "ptm/hw/driver_client.h"
#include "ptm/hw/hw_testing.h"
#include "ptm/hw/register_map.h"
#include "ptm/hw/sim_driver_server.h"

namespace ptm::hw {
namespace {

using testing::ClientOptions;
using testing::StartServer;
using testing::WaitFor;

RegisterMap Map(const std::string& name) {
  RegisterMap m;
  EXPECT_TRUE(RegisterMap::Named(name, &m)) << name;
  return m;
}

// A plain libmodbus client of a simulated drive, for the register-level tests: the map's
// status and control registers one word at a time. Closed when it goes out of scope.
class RawClient {
 public:
  RawClient(const RegisterMap& map, int port) : map_(map), ctx_(modbus_new_tcp("127.0.0.1", port)) {
    if (ctx_ == nullptr) return;
    modbus_set_response_timeout(ctx_, 5, 0);
    connected_ = modbus_connect(ctx_) == 0;
    modbus_set_slave(ctx_, 1);
  }
  ~RawClient() {
    if (ctx_ == nullptr) return;
    modbus_close(ctx_);
    modbus_free(ctx_);
  }
  RawClient(const RawClient&) = delete;
  RawClient& operator=(const RawClient&) = delete;
  bool connected() const { return connected_; }
  modbus_t* ctx() const { return ctx_; }
  int Status() const {
    uint16_t w = 0;
    EXPECT_EQ(modbus_read_registers(ctx_, map_.status.address, 1, &w), 1);
    return static_cast<int>(w);
  }
  void Control(int word) const { EXPECT_EQ(modbus_write_register(ctx_, map_.control.address, word), 1); }

 private:
  const RegisterMap& map_;
  modbus_t* ctx_;
  bool connected_ = false;
};

TEST(RegisterMap, NamedMapsAreValidAndCarryTheirProfile) {
  for (const char* name : {"default", "oriental_az", "cia402_lexium32"}) {
    std::string why;
    EXPECT_TRUE(Map(name).Check(&why)) << name << ": " << why;
  }
  RegisterMap m;
  EXPECT_FALSE(RegisterMap::Named("oriental", &m));
  EXPECT_EQ(Map("oriental_az").profile, DriveProfile::kOrientalAz);
  EXPECT_EQ(Map("cia402_lexium32").profile, DriveProfile::kCia402);
  // Published addresses (register_map.cc cites the manuals).
  EXPECT_EQ(Map("oriental_az").actual_position.address, 0x00CC);
  EXPECT_EQ(Map("oriental_az").control.address, 0x007D);
  EXPECT_EQ(Map("cia402_lexium32").control.address, 6914);
  EXPECT_EQ(Map("cia402_lexium32").actual_position.address, 7706);
  // 1000 steps and 16384 user units per revolution.
  EXPECT_NEAR(Map("oriental_az").actual_position.scale * 1000.0, 2 * M_PI, 1e-12);
  EXPECT_NEAR(Map("cia402_lexium32").actual_position.scale * 16384.0, 2 * M_PI, 1e-12);
}

TEST(RegisterMap, ProfilesRequireTheirRegisters) {
  std::string why;
  RegisterMap az = Map("oriental_az");
  az.trigger = RegisterField();
  EXPECT_FALSE(az.Check(&why));
  EXPECT_NE(why.find("trigger"), std::string::npos) << why;
  RegisterMap cia = Map("cia402_lexium32");
  cia.mode = RegisterField();
  EXPECT_FALSE(cia.Check(&why));
  EXPECT_NE(why.find("mode"), std::string::npos) << why;
  ParseDriveProfile("cia402", &cia.profile);
  EXPECT_EQ(cia.profile, DriveProfile::kCia402);
  DriveProfile p;
  EXPECT_FALSE(ParseDriveProfile("canopen", &p));
}

class DriveProfileTest : public ::testing::TestWithParam<std::string> {};

TEST_P(DriveProfileTest, EnableMoveReadAlarmResetAndHome) {
  const RegisterMap map = Map(GetParam());
  const double resolution = map.actual_position.scale;  // rad per count
  SimDriverServerOptions so;
  so.initial_pan_rad = 0.3;
  so.initial_tilt_rad = -0.2;
  so.home_pan_rad = 0.1;
  auto server = StartServer(map, so);
  DriverClient c(ClientOptions(*server), map);
  ASSERT_TRUE(c.Connect().ok());

  AxisReading r;
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  EXPECT_NEAR(r.position_rad, 0.3, resolution);
  EXPECT_FALSE(r.enabled);
  EXPECT_FALSE(r.alarm);

  // A target while the servo is off is stored, not executed, and does not enable it.
  ASSERT_TRUE(c.WriteTarget(Axis::kPan, -0.4).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  EXPECT_NEAR(server->true_angle_rad(Axis::kPan), 0.3, 1e-4);
  EXPECT_FALSE(server->enabled(Axis::kPan));

  // Enable and move.
  ASSERT_TRUE(c.SetEnabled(Axis::kPan, true).ok());
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  EXPECT_TRUE(r.enabled) << "status 0x" << std::hex << r.status_word;
  EXPECT_TRUE(server->enabled(Axis::kPan));
  ASSERT_TRUE(c.WriteTarget(Axis::kPan, -0.4).ok());
  ASSERT_TRUE(WaitFor([&] {
    return c.ReadAxis(Axis::kPan, &r).ok() && std::abs(r.position_rad + 0.4) < 2 * resolution && !r.moving;
  }, 10.0)) << r.position_rad;
  EXPECT_NEAR(r.position_rad, server->true_angle_rad(Axis::kPan), 2 * resolution);
  // A second target (CiA 402: a second set-point handshake).
  ASSERT_TRUE(c.WriteTarget(Axis::kPan, 0.6).ok());
  ASSERT_TRUE(WaitFor([&] {
    return c.ReadAxis(Axis::kPan, &r).ok() && std::abs(r.position_rad - 0.6) < 2 * resolution && !r.moving;
  }, 10.0)) << r.position_rad;
  // The other axis did not move.
  ASSERT_TRUE(c.ReadAxis(Axis::kTilt, &r).ok());
  EXPECT_NEAR(r.position_rad, -0.2, resolution);

  // Alarm: the servo goes off, the code is read, enable is refused until reset.
  server->SetAlarm(Axis::kPan, 0x30);
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  EXPECT_TRUE(r.alarm);
  EXPECT_EQ(r.alarm_code, 0x30);
  EXPECT_FALSE(r.enabled);
  ASSERT_TRUE(c.SetEnabled(Axis::kPan, true).ok());
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  EXPECT_FALSE(r.enabled);
  EXPECT_TRUE(r.alarm);
  ASSERT_TRUE(c.ResetAlarm(Axis::kPan).ok());
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  EXPECT_FALSE(r.alarm);
  EXPECT_EQ(r.alarm_code, 0);
  EXPECT_EQ(server->alarm_code(Axis::kPan), 0);
  ASSERT_TRUE(c.SetEnabled(Axis::kPan, true).ok());
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  EXPECT_TRUE(r.enabled);

  // Homing: to the home position, then the homed bit; a target afterwards moves again.
  EXPECT_FALSE(r.homed);
  ASSERT_TRUE(c.Home(Axis::kPan).ok());
  ASSERT_TRUE(WaitFor([&] { return c.ReadAxis(Axis::kPan, &r).ok() && r.homed; }, 10.0));
  EXPECT_NEAR(r.position_rad, 0.1, 2 * resolution);
  EXPECT_TRUE(r.enabled);
  ASSERT_TRUE(c.WriteTarget(Axis::kPan, -0.2).ok());
  ASSERT_TRUE(WaitFor([&] {
    return c.ReadAxis(Axis::kPan, &r).ok() && std::abs(r.position_rad + 0.2) < 2 * resolution && !r.moving;
  }, 10.0)) << r.position_rad;

  // Disable: the servo is off and a target is not executed.
  ASSERT_TRUE(c.SetEnabled(Axis::kPan, false).ok());
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  EXPECT_FALSE(r.enabled);
  ASSERT_TRUE(c.WriteTarget(Axis::kPan, 0.5).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  EXPECT_FALSE(server->enabled(Axis::kPan));
  EXPECT_NEAR(server->true_angle_rad(Axis::kPan), -0.2, 2 * resolution);
}

INSTANTIATE_TEST_SUITE_P(RealDrivers, DriveProfileTest,
                         ::testing::Values("default", "oriental_az", "cia402_lexium32"));

// The CiA 402 power state machine, one controlword at a time through plain libmodbus.
TEST(Cia402Sim, WalksThePowerStatesAndTakesASetPointOnlyOnTheHandshake) {
  const RegisterMap map = Map("cia402_lexium32");
  SimDriverServerOptions so;
  so.initial_pan_rad = 0.0;
  auto server = StartServer(map, so);
  const RawClient raw(map, server->port());
  ASSERT_TRUE(raw.connected());
  modbus_t* ctx = raw.ctx();
  auto status = [&] { return raw.Status(); };
  auto control = [&](int cw) { raw.Control(cw); };
  EXPECT_EQ(status() & 0x4F, 0x40);  // switch on disabled
  control(0x0F);                     // enable operation is not allowed from there
  EXPECT_EQ(status() & 0x4F, 0x40);
  control(0x06);
  EXPECT_EQ(status() & 0x6F, 0x21);  // ready to switch on
  control(0x07);
  EXPECT_EQ(status() & 0x6F, 0x23);  // switched on
  control(0x0F);
  EXPECT_EQ(status() & 0x6F, 0x27);  // operation enabled
  EXPECT_TRUE(server->enabled(Axis::kPan));

  // Profile position: a target alone is not executed; the rising edge of bit 4 takes it.
  ASSERT_EQ(modbus_write_register(ctx, map.mode.address, 1), 1);
  uint16_t words[2];
  int64_t counts;
  ASSERT_TRUE(map.target_position.ToCounts(0.3, &counts));
  map.target_position.EncodeCounts(counts, words);
  ASSERT_EQ(modbus_write_registers(ctx, map.target_position.address, 2, words), 2);
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  EXPECT_NEAR(server->target_rad(Axis::kPan), 0.0, 1e-9);
  control(0x1F);
  EXPECT_NEAR(server->target_rad(Axis::kPan), 0.3, map.target_position.scale);
  EXPECT_NE(status() & (1 << 12), 0);  // set-point acknowledge
  control(0x0F);
  EXPECT_EQ(status() & (1 << 12), 0);

  // Fault: statusword bit 3; only a fault reset leaves it, to switch on disabled.
  server->SetAlarm(Axis::kPan, 0x7A01);
  EXPECT_EQ(status() & 0x4F, 0x08);
  control(0x0F);
  EXPECT_EQ(status() & 0x4F, 0x08);
  control(0x80);
  EXPECT_EQ(status() & 0x4F, 0x40);
  uint16_t err = 1;
  ASSERT_EQ(modbus_read_registers(ctx, map.alarm.address, 1, &err), 1);
  EXPECT_EQ(err, 0);
}

// AZ: ZHOME and ALM-RST act on their rising edge; FREE turns the excitation off.
TEST(OrientalAzSim, InputsActOnEdgesAndFreeReleasesTheMotor) {
  const RegisterMap map = Map("oriental_az");
  SimDriverServerOptions so;
  so.initial_pan_rad = 0.2;
  so.home_pan_rad = 0.0;
  so.start_enabled = true;
  auto server = StartServer(map, so);
  const RawClient raw(map, server->port());
  ASSERT_TRUE(raw.connected());
  modbus_t* ctx = raw.ctx();
  auto out = [&] { return raw.Status(); };
  auto in = [&](int bits) { raw.Control(bits); };
  EXPECT_NE(out() & (1 << 5), 0);  // READY
  in(1 << 6);                      // FREE
  EXPECT_EQ(out() & (1 << 5), 0);
  EXPECT_FALSE(server->enabled(Axis::kPan));
  in(0);
  EXPECT_TRUE(server->enabled(Axis::kPan));
  // Holding ZHOME on starts one return-to-home; writing it again while on does not restart it.
  in(1 << 4);
  EXPECT_NEAR(server->target_rad(Axis::kPan), 0.0, 1e-9);
  ASSERT_TRUE(WaitFor([&] { return (out() & (1 << 4)) != 0; }, 10.0));  // HOME-END
  in(1 << 4);
  EXPECT_NE(out() & (1 << 4), 0);
  in(0);
  server->SetAlarm(Axis::kPan, 0x42);
  EXPECT_NE(out() & (1 << 7), 0);  // ALM-A
  uint16_t alarm[2];
  ASSERT_EQ(modbus_read_registers(ctx, map.alarm.address, 2, alarm), 2);
  EXPECT_EQ(alarm[0], 0);  // upper word first
  EXPECT_EQ(alarm[1], 0x42);
  in(1 << 7);  // ALM-RST
  EXPECT_EQ(out() & (1 << 7), 0);
  EXPECT_NE(out() & (1 << 5), 0);  // excited again (FREE is off)
}

// The CiA 402 touch probe as a position latch. Lexium 32's Modbus addresses of 60B8h / 60B9h /
// 60BAh are not in the shipped map (not found to cite): these are free addresses of a test map.
RegisterMap WithLatch(RegisterMap m) {
  m.latch_control.address = 8000;
  m.latch_control.is_signed = false;
  m.latch_status.address = 8002;
  m.latch_status.is_signed = false;
  m.latch_position = m.actual_position;
  m.latch_position.address = 8004;
  return m;
}

TEST(RegisterMap, ALatchNeedsAllItsRegistersAndTheCia402Profile) {
  std::string why;
  EXPECT_TRUE(WithLatch(Map("cia402_lexium32")).Check(&why)) << why;
  RegisterMap m = WithLatch(Map("cia402_lexium32"));
  m.latch_status = RegisterField();
  EXPECT_FALSE(m.Check(&why));
  EXPECT_NE(why.find("latch"), std::string::npos) << why;
  RegisterMap az = Map("oriental_az");
  az.latch_control.address = 8000;
  az.latch_status.address = 8002;
  az.latch_position = az.actual_position;
  az.latch_position.address = 8004;
  EXPECT_FALSE(az.Check(&why));
  EXPECT_NE(why.find("cia402"), std::string::npos) << why;
}

TEST(DriverClient, ReadsThePositionLatchedOnTheInputEdge) {
  const RegisterMap map = WithLatch(Map("cia402_lexium32"));
  SimDriverServerOptions so;
  so.pan_motor.max_velocity_rad_s = 0.5;  // a move of about 5 s: the latches land mid-move
  auto server = StartServer(map, so);
  DriverClient c(ClientOptions(*server), map);
  ASSERT_TRUE(c.Connect().ok());
  DriverClient plain(ClientOptions(*server), Map("cia402_lexium32"));
  ASSERT_TRUE(plain.Connect().ok());
  EXPECT_EQ(plain.ArmLatch(Axis::kPan).code, StatusCode::kInvalidArgument);

  ASSERT_TRUE(c.ArmLatch(Axis::kPan).ok());
  ASSERT_TRUE(c.ArmLatch(Axis::kTilt).ok());
  LatchReading l;
  ASSERT_TRUE(c.ReadLatch(Axis::kPan, &l).ok());
  EXPECT_FALSE(l.stored);
  ASSERT_TRUE(c.SetEnabled(Axis::kPan, true).ok());
  ASSERT_TRUE(c.WriteTarget(Axis::kPan, 2.5).ok());
  ASSERT_TRUE(WaitFor([&] { return server->true_angle_rad(Axis::kPan) > 0.2; }, 10.0));
  // The camera's trigger: the latch holds the angle at that instant, whenever it is read.
  const int64_t t0 = SteadyNowNs();
  server->FireLatchInput(t0);
  double pan0, tilt0;
  ASSERT_TRUE(server->TrueAnglesAt(t0, &pan0, &tilt0));
  ASSERT_TRUE(c.ReadLatch(Axis::kPan, &l).ok());
  EXPECT_TRUE(l.stored);
  EXPECT_NEAR(l.position_rad, pan0, map.latch_position.scale);
  ASSERT_TRUE(c.ReadLatch(Axis::kTilt, &l).ok());
  EXPECT_TRUE(l.stored);
  EXPECT_NEAR(l.position_rad, tilt0, map.latch_position.scale);
  // First event: a later edge does not overwrite it until the latch is armed again.
  ASSERT_TRUE(WaitFor([&] { return server->true_angle_rad(Axis::kPan) > pan0 + 0.05; }, 10.0));
  server->FireLatchInput(SteadyNowNs());
  ASSERT_TRUE(c.ReadLatch(Axis::kPan, &l).ok());
  EXPECT_NEAR(l.position_rad, pan0, map.latch_position.scale);
  ASSERT_TRUE(c.ArmLatch(Axis::kPan).ok());
  ASSERT_TRUE(c.ReadLatch(Axis::kPan, &l).ok());
  EXPECT_FALSE(l.stored);
  const int64_t t1 = SteadyNowNs();
  server->FireLatchInput(t1);
  double pan1, tilt1;
  ASSERT_TRUE(server->TrueAnglesAt(t1, &pan1, &tilt1));
  ASSERT_TRUE(c.ReadLatch(Axis::kPan, &l).ok());
  EXPECT_TRUE(l.stored);
  EXPECT_NEAR(l.position_rad, pan1, map.latch_position.scale);
  EXPECT_GT(pan1, pan0 + 0.05);
  EXPECT_EQ(server->num_latches(), 3);  // pan, tilt, pan again
}

// Continuous capture (the studio's mode): every edge overwrites the value and counts; the
// counter restarts when the probe is switched on again. The default map's latch (touch probe
// bits on the example profile), read with its counter in one block.
TEST(DriverClient, AContinuousLatchCapturesAndCountsEveryEdge) {
  const RegisterMap map = RegisterMap::Default();
  ASSERT_TRUE(map.has_latch() && map.latch_count.present());
  SimDriverServerOptions so;
  so.pan_motor.max_velocity_rad_s = 0.5;
  auto server = StartServer(map, so);
  DriverClient c(ClientOptions(*server), map);
  ASSERT_TRUE(c.Connect().ok());
  ASSERT_TRUE(c.ArmLatch(Axis::kPan, /*continuous=*/true).ok());
  LatchReading l;
  ASSERT_TRUE(c.ReadLatch(Axis::kPan, &l).ok());
  EXPECT_FALSE(l.stored);
  EXPECT_TRUE(l.has_count);
  EXPECT_EQ(l.count, 0);
  ASSERT_TRUE(c.SetEnabled(Axis::kPan, true).ok());
  ASSERT_TRUE(c.WriteTarget(Axis::kPan, 2.5).ok());
  ASSERT_TRUE(WaitFor([&] { return server->true_angle_rad(Axis::kPan) > 0.1; }, 10.0));
  double last = -1;
  for (int i = 1; i <= 3; ++i) {
    ASSERT_TRUE(WaitFor([&] { return server->true_angle_rad(Axis::kPan) > last + 0.02; }, 10.0));
    const int64_t t = SteadyNowNs();
    server->FireLatchInput(t);
    double pan, tilt;
    ASSERT_TRUE(server->TrueAnglesAt(t, &pan, &tilt));
    ASSERT_TRUE(c.ReadLatch(Axis::kPan, &l).ok());
    EXPECT_TRUE(l.stored);
    EXPECT_EQ(l.count, i);
    EXPECT_NEAR(l.position_rad, pan, map.latch_position.scale) << "edge " << i;
    EXPECT_GT(l.position_rad, last) << "edge " << i;  // overwritten by each edge
    last = l.position_rad;
  }
  ASSERT_TRUE(c.ArmLatch(Axis::kPan, true).ok());
  ASSERT_TRUE(c.ReadLatch(Axis::kPan, &l).ok());
  EXPECT_FALSE(l.stored);
  EXPECT_EQ(l.count, 0);
}

// A map's latch on a profile without one (the AZ) is refused; an edge counter needs the latch.
TEST(RegisterMap, ALatchCounterNeedsTheLatch) {
  RegisterMap m = RegisterMap::Default();
  std::string why;
  EXPECT_TRUE(m.Check(&why)) << why;
  m.latch_control = m.latch_status = m.latch_position = RegisterField();
  EXPECT_FALSE(m.Check(&why));
  EXPECT_NE(why.find("latch_count"), std::string::npos) << why;
}

}  // namespace
}  // namespace ptm::hw

// DriverClient against the simulated driver: a real libmodbus TCP server on loopback.
#include "ptm/hw/driver_client.h"

#include <gtest/gtest.h>

#include <cmath>

#include "ptm/hw/hw_testing.h"
#include "ptm/hw/sim_driver_server.h"

namespace ptm::hw {
namespace {

using testing::ClientOptions;
using testing::StartServer;
using testing::WaitFor;

TEST(DriverClient, RejectsBadOptions) {
  DriverOptions o;
  o.port = 0;
  EXPECT_THROW(DriverClient(o, RegisterMap::Default()), std::invalid_argument);
  o = DriverOptions{};
  o.protocol = Protocol::kRtu;  // no serial device
  try {
    DriverClient c(o, RegisterMap::Default());
    FAIL() << "expected invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("serial_device"), std::string::npos) << e.what();
  }
  RegisterMap bad = RegisterMap::Default();
  bad.actual_position.num_words = 3;
  EXPECT_THROW(DriverClient(DriverOptions{}, bad), std::invalid_argument);
}

TEST(DriverClient, RtuUsesTheSameCodePathAndReportsAMissingDevice) {
  DriverOptions o;
  o.protocol = Protocol::kRtu;
  o.serial_device = "/dev/ptm-no-such-serial-port";
  DriverClient c(o, RegisterMap::Default());
  const Status s = c.Connect();
  EXPECT_EQ(s.code, StatusCode::kConnection);
  EXPECT_NE(s.message.find("/dev/ptm-no-such-serial-port"), std::string::npos) << s.message;
  AxisReading r;
  EXPECT_EQ(c.ReadAxis(Axis::kPan, &r).code, StatusCode::kConnection);
}

TEST(DriverClient, EnableMoveAndReadBack) {
  SimDriverServerOptions so;
  so.initial_pan_rad = 0.2;
  so.initial_tilt_rad = 0.4;
  auto server = StartServer(RegisterMap::Default(), so);
  DriverClient c(ClientOptions(*server), RegisterMap::Default());
  ASSERT_TRUE(c.Connect().ok());
  AxisReading r;
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  EXPECT_NEAR(r.position_rad, 0.2, 1e-4);
  EXPECT_FALSE(r.enabled);
  ASSERT_TRUE(c.ReadAxis(Axis::kTilt, &r).ok());
  EXPECT_NEAR(r.position_rad, 0.4, 1e-4);
  EXPECT_TRUE(r.has_driver_timestamp);
  EXPECT_TRUE(r.has_velocity);
  EXPECT_GT(r.request_duration_ns, 0);

  // A target written while the servo is off is not executed.
  ASSERT_TRUE(c.WriteTarget(Axis::kPan, -0.5).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  EXPECT_NEAR(server->true_angle_rad(Axis::kPan), 0.2, 1e-4);

  ASSERT_TRUE(c.SetEnabled(Axis::kPan, true).ok());
  ASSERT_TRUE(c.SetEnabled(Axis::kTilt, true).ok());
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  EXPECT_TRUE(r.enabled);
  ASSERT_TRUE(c.WriteTarget(Axis::kPan, -0.5).ok());
  ASSERT_TRUE(c.WriteTarget(Axis::kTilt, 1.0).ok());
  // Mid-move: moving bit and a velocity of the right sign.
  ASSERT_TRUE(WaitFor([&] { return c.ReadAxis(Axis::kPan, &r).ok() && r.moving && r.velocity_rad_s < -0.5; }, 1.0));
  ASSERT_TRUE(WaitFor([&] {
    AxisReading p, t;
    return c.ReadAxis(Axis::kPan, &p).ok() && c.ReadAxis(Axis::kTilt, &t).ok() &&
           std::abs(p.position_rad + 0.5) < 1e-3 && std::abs(t.position_rad - 1.0) < 1e-3 && !p.moving;
  }, 3.0));
  // The reading is the true angle to the encoder's and the map's resolution.
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  EXPECT_NEAR(r.position_rad, server->true_angle_rad(Axis::kPan), 2 * 2 * M_PI / (1 << 17));
  // The driver clock advances with real time (us counter).
  AxisReading r2;
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r2).ok());
  const double clock_ratio = double(r2.driver_timestamp_ns - r.driver_timestamp_ns) /
                             double(r2.host_timestamp_ns - r.host_timestamp_ns);
  EXPECT_NEAR(clock_ratio, 1.0, 0.15);

  // Home: servo on, move to home, homed bit.
  ASSERT_TRUE(c.Home(Axis::kPan).ok());
  ASSERT_TRUE(WaitFor([&] { return c.ReadAxis(Axis::kPan, &r).ok() && r.homed; }, 3.0));
  EXPECT_NEAR(r.position_rad, 0.0, 1e-3);
  ASSERT_TRUE(c.SetEnabled(Axis::kPan, false).ok());
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  EXPECT_FALSE(r.enabled);
  EXPECT_FALSE(server->enabled(Axis::kPan));

  // Targets outside the map's plausible range are refused before they reach the wire.
  EXPECT_EQ(c.WriteTarget(Axis::kPan, 10.0).code, StatusCode::kOutOfRange);
}

TEST(DriverClient, LowWordFirstInputRegisterMapWorksEndToEnd) {
  RegisterMap m = RegisterMap::Default();
  for (RegisterField* f : {&m.target_position, &m.actual_position, &m.actual_velocity, &m.timestamp}) {
    f->word_order = WordOrder::kLowFirst;
  }
  m.actual_position.table = RegisterTable::kInput;
  m.actual_position.address = 100;
  m.actual_position.scale = 2 * M_PI / 10000.0;  // a coarser driver than the encoder
  m.status.table = RegisterTable::kInput;
  m.status.address = 102;
  SimDriverServerOptions so;
  so.initial_pan_rad = -1.234;
  auto server = StartServer(m, so);
  DriverClient c(ClientOptions(*server), m);
  ASSERT_TRUE(c.Connect().ok());
  AxisReading r;
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  EXPECT_NEAR(r.position_rad, -1.234, 2 * M_PI / 10000.0);
  ASSERT_TRUE(c.SetEnabled(Axis::kPan, true).ok());
  ASSERT_TRUE(c.WriteTarget(Axis::kPan, 0.75).ok());
  ASSERT_TRUE(WaitFor([&] { return std::abs(server->true_angle_rad(Axis::kPan) - 0.75) < 1e-4; }, 3.0));
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  EXPECT_TRUE(r.enabled);
  EXPECT_NEAR(r.position_rad, 0.75, 2 * M_PI / 10000.0 + 1e-4);
}

TEST(DriverClient, ClassifiesEveryInjectedFault) {
  auto server = StartServer();
  DriverClient c(ClientOptions(*server, 25.0), RegisterMap::Default());
  ASSERT_TRUE(c.Connect().ok());
  AxisReading r;
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());

  server->SetFault(ServerFault::kException);
  Status s = c.ReadAxis(Axis::kPan, &r);
  EXPECT_EQ(s.code, StatusCode::kException) << s.message;
  EXPECT_NE(s.message.find("pan"), std::string::npos);
  EXPECT_TRUE(c.connected());  // an exception is an answer: the link is fine

  server->SetFault(ServerFault::kOutOfRange);
  s = c.ReadAxis(Axis::kTilt, &r);
  EXPECT_EQ(s.code, StatusCode::kOutOfRange) << s.message;
  EXPECT_NE(s.message.find("plausible range"), std::string::npos) << s.message;

  server->SetFault(ServerFault::kSilent);
  const int64_t t0 = SteadyNowNs();
  s = c.ReadAxis(Axis::kPan, &r);
  const double waited_ms = (SteadyNowNs() - t0) * 1e-6;
  EXPECT_EQ(s.code, StatusCode::kTimeout) << s.message;
  EXPECT_GE(waited_ms, 20.0);
  EXPECT_LT(waited_ms, 500.0);
  EXPECT_FALSE(c.connected());  // dropped: a late answer must not be read as the next one

  server->SetFault(ServerFault::kDisconnect);
  ASSERT_TRUE(WaitFor([&] {
    c.Close();
    return !c.Connect().ok();
  }, 1.0));
  s = c.Connect();
  EXPECT_EQ(s.code, StatusCode::kConnection) << s.message;

  server->SetFault(ServerFault::kNone);
  ASSERT_TRUE(WaitFor([&] { return c.Connect().ok(); }, 2.0));
  EXPECT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
}

TEST(DriverClient, DetectsAConnectionDroppedMidRun) {
  auto server = StartServer();
  DriverClient c(ClientOptions(*server), RegisterMap::Default());
  ASSERT_TRUE(c.Connect().ok());
  AxisReading r;
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  server->SetFault(ServerFault::kDisconnect);
  ASSERT_TRUE(WaitFor([&] { return !c.ReadAxis(Axis::kPan, &r).ok(); }, 1.0));
  EXPECT_FALSE(c.connected());
  server->SetFault(ServerFault::kNone);
  ASSERT_TRUE(WaitFor([&] { return c.Connect().ok() && c.ReadAxis(Axis::kPan, &r).ok(); }, 2.0));
}

TEST(DriverClient, RetriesALateAnswerOnAFreshConnection) {
  auto server = StartServer();
  DriverOptions o = ClientOptions(*server, 20.0);
  AxisReading r;
  {
    o.retries = 0;
    DriverClient c(o, RegisterMap::Default());
    ASSERT_TRUE(c.Connect().ok());
    server->DelayReplies(1, 60.0);
    EXPECT_EQ(c.ReadAxis(Axis::kPan, &r).code, StatusCode::kTimeout);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(80));
  o.retries = 1;
  DriverClient c(o, RegisterMap::Default());
  ASSERT_TRUE(c.Connect().ok());
  for (int i = 0; i < 5; ++i) {  // the late answer to the first try is never taken for the retry's
    server->DelayReplies(1, 30.0);  // after the first try's 20 ms, before the retry's
    const Status s = c.ReadAxis(Axis::kPan, &r);
    EXPECT_TRUE(s.ok()) << s.message;
    EXPECT_TRUE(c.connected());
    ASSERT_TRUE(c.WriteTarget(Axis::kPan, 0.01 * i).ok());
  }
  EXPECT_GE(c.num_requests(), 15);
}

TEST(DriverClient, UnknownUnitIdIsAnException) {
  auto server = StartServer();
  DriverOptions o = ClientOptions(*server);
  o.tilt_unit = 9;
  DriverClient c(o, RegisterMap::Default());
  ASSERT_TRUE(c.Connect().ok());
  AxisReading r;
  EXPECT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  EXPECT_EQ(c.ReadAxis(Axis::kTilt, &r).code, StatusCode::kException);
}

}  // namespace
}  // namespace ptm::hw

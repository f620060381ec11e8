// DriverClient against the simulated driver: a real libmodbus TCP server on loopback.
#include "ptm/hw/driver_client.h"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <pty.h>
#include <sys/select.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <map>
#include <thread>
#include <vector>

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

// A minimal Modbus RTU slave on the master side of a pseudo-terminal, serving holding registers
// of two unit ids (functions 0x03, 0x06, 0x10), so the client's RTU path (modbus_new_rtu,
// framing, CRC, unit ids) is exercised end to end on a real tty.
class PtyRtuSlave {
 public:
  PtyRtuSlave() {
    char name[256];
    if (openpty(&master_, &slave_, name, nullptr, nullptr) != 0) return;
    termios t;
    tcgetattr(slave_, &t);
    cfmakeraw(&t);
    tcsetattr(slave_, TCSANOW, &t);
    device_ = name;
    thread_ = std::thread([this] { Run(); });
  }
  ~PtyRtuSlave() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (master_ >= 0) close(master_);
    if (slave_ >= 0) close(slave_);
  }
  const std::string& device() const { return device_; }
  std::map<int, std::vector<uint16_t>> regs{{1, std::vector<uint16_t>(64)}, {2, std::vector<uint16_t>(64)}};
  std::atomic<int> frames{0};

  static uint16_t Crc(const uint8_t* b, size_t n) {
    uint16_t crc = 0xFFFF;
    for (size_t i = 0; i < n; ++i) {
      crc ^= b[i];
      for (int k = 0; k < 8; ++k) crc = (crc & 1) ? (crc >> 1) ^ 0xA001 : crc >> 1;
    }
    return crc;
  }

 private:
  void Reply(std::vector<uint8_t> r) {
    const uint16_t c = Crc(r.data(), r.size());
    r.push_back(c & 0xFF);
    r.push_back(c >> 8);
    if (write(master_, r.data(), r.size()) != static_cast<ssize_t>(r.size())) return;
  }
  void Run() {
    std::vector<uint8_t> buf;
    while (!stop_) {
      fd_set set;
      FD_ZERO(&set);
      FD_SET(master_, &set);
      timeval tv{0, 2000};
      if (select(master_ + 1, &set, nullptr, nullptr, &tv) > 0) {
        uint8_t tmp[256];
        const ssize_t n = read(master_, tmp, sizeof(tmp));
        if (n > 0) buf.insert(buf.end(), tmp, tmp + n);
      }
      // Frames: 0x03 / 0x06 are 8 bytes; 0x10 is 9 + byte count.
      while (buf.size() >= 8) {
        size_t len = buf[1] == 0x10 ? 9 + buf[6] : 8;
        if (buf.size() < len) break;
        const uint16_t crc = Crc(buf.data(), len - 2);
        const bool crc_ok = buf[len - 2] == (crc & 0xFF) && buf[len - 1] == (crc >> 8);
        const int unit = buf[0], fn = buf[1];
        const int addr = (buf[2] << 8) | buf[3];
        auto it = regs.find(unit);
        if (crc_ok && it != regs.end()) {
          ++frames;
          std::vector<uint16_t>& r = it->second;
          if (fn == 0x03) {
            const int count = (buf[4] << 8) | buf[5];
            std::vector<uint8_t> out{static_cast<uint8_t>(unit), 0x03, static_cast<uint8_t>(2 * count)};
            for (int i = 0; i < count; ++i) {
              out.push_back(r[addr + i] >> 8);
              out.push_back(r[addr + i] & 0xFF);
            }
            Reply(out);
          } else if (fn == 0x06) {
            r[addr] = static_cast<uint16_t>((buf[4] << 8) | buf[5]);
            Reply(std::vector<uint8_t>(buf.begin(), buf.begin() + 6));
          } else if (fn == 0x10) {
            const int count = (buf[4] << 8) | buf[5];
            for (int i = 0; i < count; ++i) r[addr + i] = static_cast<uint16_t>((buf[7 + 2 * i] << 8) | buf[8 + 2 * i]);
            Reply(std::vector<uint8_t>(buf.begin(), buf.begin() + 6));
          }
        }
        buf.erase(buf.begin(), buf.begin() + len);
      }
    }
  }
  int master_ = -1, slave_ = -1;
  std::string device_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
};

TEST(DriverClient, RtuOverAPseudoTerminal) {
  PtyRtuSlave slave;
  ASSERT_FALSE(slave.device().empty()) << "openpty failed";
  const RegisterMap map = RegisterMap::Default();
  // The tilt axis (unit 2) sits at -0.75 rad, status enabled + homed.
  int64_t counts;
  ASSERT_TRUE(map.actual_position.ToCounts(-0.75, &counts));
  map.actual_position.EncodeCounts(counts, &slave.regs[2][map.actual_position.address]);
  slave.regs[2][map.status.address] = 0b11;
  DriverOptions o;
  o.protocol = Protocol::kRtu;
  o.serial_device = slave.device();
  o.baud = 115200;
  o.response_timeout_ms = 5000.0;  // no loaded machine reaches it
  o.name = "rtu-test";
  DriverClient c(o, map);
  const Status s = c.Connect();
  ASSERT_TRUE(s.ok()) << s.message;
  AxisReading r;
  const Status rs = c.ReadAxis(Axis::kTilt, &r);
  ASSERT_TRUE(rs.ok()) << rs.message;
  EXPECT_NEAR(r.position_rad, -0.75, map.actual_position.scale);
  EXPECT_TRUE(r.enabled);
  EXPECT_TRUE(r.homed);
  EXPECT_FALSE(r.alarm);
  // Writes land in the right unit's registers, 32-bit high word first.
  ASSERT_TRUE(c.WriteTarget(Axis::kPan, 1.25).ok());
  ASSERT_TRUE(c.SetEnabled(Axis::kPan, true).ok());
  EXPECT_NEAR(map.target_position.FromCounts(map.target_position.DecodeCounts(
                  &slave.regs[1][map.target_position.address])),
              1.25, map.target_position.scale);
  EXPECT_EQ(slave.regs[1][map.control.address], map.control_enable);
  EXPECT_EQ(slave.regs[2][map.control.address], 0);
  EXPECT_EQ(slave.frames.load(), 3);
}

TEST(DriverClient, EnableMoveAndReadBack) {
  SimDriverServerOptions so;
  so.initial_pan_rad = 0.2;
  so.initial_tilt_rad = 0.4;
  so.pan_motor.max_velocity_rad_s = 0.35;  // the move below lasts 2 s: a slow poller sees it
  auto server = StartServer(RegisterMap::Default(), so);
  DriverClient c(ClientOptions(*server, 5000.0), RegisterMap::Default());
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
  ASSERT_TRUE(WaitFor([&] {
    return c.ReadAxis(Axis::kPan, &r).ok() && r.moving && r.velocity_rad_s < -0.3;
  }, 10.0));
  ASSERT_TRUE(WaitFor([&] {
    AxisReading p, t;
    return c.ReadAxis(Axis::kPan, &p).ok() && c.ReadAxis(Axis::kTilt, &t).ok() &&
           std::abs(p.position_rad + 0.5) < 1e-3 && std::abs(t.position_rad - 1.0) < 1e-3 && !p.moving;
  }, 10.0));
  // The reading is the true angle to the encoder's and the map's resolution.
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  EXPECT_NEAR(r.position_rad, server->true_angle_rad(Axis::kPan), 2 * 2 * M_PI / (1 << 17));
  // The driver clock advances with real time (us counter): each latch lies inside its request,
  // so the clocks' advances differ by at most half of both requests' durations.
  AxisReading r2;
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r2).ok());
  const int64_t driver_advance = r2.driver_timestamp_ns - r.driver_timestamp_ns;
  const int64_t host_advance = r2.host_timestamp_ns - r.host_timestamp_ns;
  EXPECT_LE(std::llabs(driver_advance - host_advance),
            (r.request_duration_ns + r2.request_duration_ns) / 2 + 2000);

  // Home: servo on, move to home, homed bit.
  ASSERT_TRUE(c.Home(Axis::kPan).ok());
  ASSERT_TRUE(WaitFor([&] { return c.ReadAxis(Axis::kPan, &r).ok() && r.homed; }, 10.0));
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
  ASSERT_TRUE(WaitFor([&] { return std::abs(server->true_angle_rad(Axis::kPan) - 0.75) < 1e-4; }, 10.0));
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  EXPECT_TRUE(r.enabled);
  EXPECT_NEAR(r.position_rad, 0.75, 2 * M_PI / 10000.0 + 1e-4);
}

TEST(DriverClient, ClassifiesEveryInjectedFault) {
  auto server = StartServer();
  DriverClient c(ClientOptions(*server), RegisterMap::Default());
  ASSERT_TRUE(c.Connect().ok());
  DriverClient quick(ClientOptions(*server, 100.0), RegisterMap::Default());  // for the timeout
  ASSERT_TRUE(quick.Connect().ok());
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
  s = quick.ReadAxis(Axis::kPan, &r);
  const double waited_ms = (SteadyNowNs() - t0) * 1e-6;
  EXPECT_EQ(s.code, StatusCode::kTimeout) << s.message;
  EXPECT_GE(waited_ms, 100.0);  // it waited its own timeout, not the default
  EXPECT_LT(waited_ms, 5000.0);
  EXPECT_FALSE(quick.connected());  // dropped: a late answer must not be read as the next one

  server->SetFault(ServerFault::kDisconnect);
  ASSERT_TRUE(WaitFor([&] {
    c.Close();
    return !c.Connect().ok();
  }, 10.0));
  s = c.Connect();
  EXPECT_EQ(s.code, StatusCode::kConnection) << s.message;

  server->SetFault(ServerFault::kNone);
  ASSERT_TRUE(WaitFor([&] { return c.Connect().ok(); }, 10.0));
  EXPECT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
}

TEST(DriverClient, DetectsAConnectionDroppedMidRun) {
  auto server = StartServer();
  DriverClient c(ClientOptions(*server), RegisterMap::Default());
  ASSERT_TRUE(c.Connect().ok());
  AxisReading r;
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  server->SetFault(ServerFault::kDisconnect);
  ASSERT_TRUE(WaitFor([&] { return !c.ReadAxis(Axis::kPan, &r).ok(); }, 10.0));
  EXPECT_FALSE(c.connected());
  server->SetFault(ServerFault::kNone);
  ASSERT_TRUE(WaitFor([&] { return c.Connect().ok() && c.ReadAxis(Axis::kPan, &r).ok(); }, 10.0));
}

TEST(DriverClient, RetriesALateAnswerOnAFreshConnection) {
  auto server = StartServer();
  // Wide margins: the answer comes 300 ms after the first try's timeout, and 700 ms before the
  // retry's (the server sleeps meanwhile and then answers the retry at once).
  DriverOptions o = ClientOptions(*server, 1000.0);
  AxisReading r;
  {
    o.retries = 0;
    DriverClient c(o, RegisterMap::Default());
    ASSERT_TRUE(c.Connect().ok());
    server->DelayReplies(1, 1300.0);
    EXPECT_EQ(c.ReadAxis(Axis::kPan, &r).code, StatusCode::kTimeout);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  o.retries = 1;
  DriverClient c(o, RegisterMap::Default());
  ASSERT_TRUE(c.Connect().ok());
  for (int i = 0; i < 2; ++i) {  // the late answer to the first try is never taken for the retry's
    server->DelayReplies(1, 1300.0);
    const Status s = c.ReadAxis(Axis::kPan, &r);
    EXPECT_TRUE(s.ok()) << s.message;
    EXPECT_TRUE(c.connected());
    ASSERT_TRUE(c.WriteTarget(Axis::kPan, 0.01 * i).ok());
  }
  // 4 without any retry.
  EXPECT_GE(c.num_requests(), 5);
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


// The simulated driver's own faults, read back through a real client.
TEST(SimDriverServer, AnAlarmTurnsTheServoOffAndRefusesEnableUntilCleared) {
  auto server = StartServer();
  DriverClient c(ClientOptions(*server), RegisterMap::Default());
  ASSERT_TRUE(c.Connect().ok());
  ASSERT_TRUE(c.SetEnabled(Axis::kTilt, true).ok());
  AxisReading r;
  ASSERT_TRUE(c.ReadAxis(Axis::kTilt, &r).ok());
  EXPECT_TRUE(r.enabled);
  EXPECT_FALSE(r.alarm);
  EXPECT_EQ(r.alarm_code, 0);
  EXPECT_THROW(server->SetAlarm(Axis::kTilt, 0), std::invalid_argument);
  server->SetAlarm(Axis::kTilt, 0x31);
  ASSERT_TRUE(c.ReadAxis(Axis::kTilt, &r).ok());
  EXPECT_TRUE(r.alarm);
  EXPECT_EQ(r.alarm_code, 0x31);
  EXPECT_FALSE(r.enabled);
  EXPECT_EQ((r.status_word >> RegisterMap::Default().status_alarm_bit) & 1, 1);
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());  // the other axis is untouched
  EXPECT_FALSE(r.alarm);
  // Enable and home are refused while the alarm lasts.
  ASSERT_TRUE(c.SetEnabled(Axis::kTilt, true).ok());
  ASSERT_TRUE(c.Home(Axis::kTilt).ok());
  ASSERT_TRUE(c.ReadAxis(Axis::kTilt, &r).ok());
  EXPECT_FALSE(r.enabled);
  EXPECT_FALSE(server->enabled(Axis::kTilt));
  // Cleared, the servo stays off until enabled again.
  server->ClearAlarm(Axis::kTilt);
  ASSERT_TRUE(c.ReadAxis(Axis::kTilt, &r).ok());
  EXPECT_FALSE(r.alarm);
  EXPECT_EQ(r.alarm_code, 0);
  EXPECT_FALSE(r.enabled);
  ASSERT_TRUE(c.SetEnabled(Axis::kTilt, true).ok());
  ASSERT_TRUE(c.ReadAxis(Axis::kTilt, &r).ok());
  EXPECT_TRUE(r.enabled);
}

TEST(SimDriverServer, AResetDropsTheConnectionRestartsTheClockAndTurnsTheServosOff) {
  SimDriverServerOptions so;
  so.realtime = false;  // lock-step: the driver's clock is exactly the simulated time
  auto server = StartServer(RegisterMap::Default(), so);
  DriverClient c(ClientOptions(*server), RegisterMap::Default());
  ASSERT_TRUE(c.Connect().ok());
  ASSERT_TRUE(c.SetEnabled(Axis::kPan, true).ok());
  ASSERT_TRUE(c.WriteTarget(Axis::kPan, 0.3).ok());
  server->AdvanceTo(2'000'000'000);
  AxisReading before;
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &before).ok());
  ASSERT_TRUE(before.has_driver_timestamp);
  EXPECT_EQ(before.driver_timestamp_ns, 2'000'000'000);
  EXPECT_NEAR(before.position_rad, 0.3, 1e-3);
  server->SetAlarm(Axis::kTilt, 7);
  server->Reset(20.0);
  EXPECT_EQ(server->num_resets(), 1);
  AxisReading r;
  const Status s = c.ReadAxis(Axis::kPan, &r);
  EXPECT_EQ(s.code, StatusCode::kConnection) << s.message;
  EXPECT_FALSE(c.connected());
  ASSERT_TRUE(WaitFor([&] { return c.Connect().ok(); }, 10.0));  // after the boot time
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  EXPECT_FALSE(r.enabled);
  EXPECT_EQ(r.driver_timestamp_ns, 0);            // the clock restarted from 0
  EXPECT_NEAR(r.position_rad, 0.3, 1e-3);         // at rest where it was
  EXPECT_EQ(server->target_rad(Axis::kPan), server->true_angle_rad(Axis::kPan));
  ASSERT_TRUE(c.ReadAxis(Axis::kTilt, &r).ok());
  EXPECT_FALSE(r.alarm);  // a reset clears alarms
  EXPECT_FALSE(r.enabled);
}

TEST(SimDriverServer, AStuckAxisHoldsWithItsServoOnAndGoesOnWhenReleased) {
  auto server = StartServer();
  DriverClient c(ClientOptions(*server), RegisterMap::Default());
  ASSERT_TRUE(c.Connect().ok());
  ASSERT_TRUE(c.SetEnabled(Axis::kPan, true).ok());
  server->SetStuck(Axis::kPan, true);
  EXPECT_TRUE(server->stuck(Axis::kPan));
  const double at = server->true_angle_rad(Axis::kPan);
  ASSERT_TRUE(c.WriteTarget(Axis::kPan, at + 0.5).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // far longer than the move takes
  AxisReading r;
  ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
  EXPECT_TRUE(r.enabled);
  EXPECT_NEAR(r.position_rad, at, 1e-3);
  server->SetStuck(Axis::kPan, false);
  EXPECT_TRUE(WaitFor(
      [&] { return std::abs(server->true_angle_rad(Axis::kPan) - (at + 0.5)) < 1e-3; }, 10.0));
}

}  // namespace
}  // namespace ptm::hw

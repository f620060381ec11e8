// HeadLink's state machine against the simulated driver on loopback, through every fault.
#include "ptm/hw/head_link.h"

#include <gtest/gtest.h>
#include <modbus.h>

#include <cerrno>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "ptm/hw/hw_testing.h"

namespace ptm::hw {
namespace {

using testing::ClientOptions;
using testing::StartServer;
using testing::WaitFor;

struct Fixture {
  std::unique_ptr<SimDriverServer> server;
  std::vector<std::string> lines;
  std::unique_ptr<HeadLink> link;

  // Normal tests use a response timeout no loaded test machine reaches; the fault test of a
  // silent driver a shorter one, since every attempt then waits for it.
  explicit Fixture(HeadLinkOptions o = {}, double timeout_ms = 2000.0, bool realtime = true) {
    SimDriverServerOptions so;
    so.initial_pan_rad = 0.1;
    so.initial_tilt_rad = 0.5;
    so.realtime = realtime;
    server = StartServer(RegisterMap::Default(), so);
    o.backoff_initial_ms = 5.0;
    o.backoff_max_ms = 40.0;
    link = std::make_unique<HeadLink>("cam3", ClientOptions(*server, timeout_ms), RegisterMap::Default(), o,
                                      [this](const std::string& l) { lines.push_back(l); });
  }
  // Polls at ~1 kHz for `seconds`.
  void Run(double seconds) {
    const int64_t end = SteadyNowNs() + static_cast<int64_t>(seconds * 1e9);
    while (SteadyNowNs() < end) {
      link->Poll(SteadyNowNs());
      std::this_thread::sleep_for(std::chrono::microseconds(700));
    }
  }
  bool RunUntil(HeadState want, double timeout_s) {
    return WaitFor([&] { return link->Poll(SteadyNowNs()) == want; }, timeout_s);
  }
};

TEST(HeadLink, ConnectsEnablesCommandsAndSamples) {
  Fixture f;
  EXPECT_EQ(f.link->State(), HeadState::kIdle);
  EXPECT_FALSE(f.link->LatestSample().has_value());
  ASSERT_EQ(f.link->Poll(SteadyNowNs()), HeadState::kOk) << f.link->last_error();
  EXPECT_TRUE(f.server->enabled(Axis::kPan));
  EXPECT_TRUE(f.server->enabled(Axis::kTilt));
  auto s = f.link->LatestSample();
  ASSERT_TRUE(s.has_value());
  EXPECT_NEAR(s->pan_rad, 0.1, 1e-4);
  EXPECT_NEAR(s->tilt_rad, 0.5, 1e-4);
  f.link->Command(-0.3, 0.9);
  ASSERT_TRUE(WaitFor([&] {
    f.link->Poll(SteadyNowNs());
    auto x = f.link->LatestSample();
    return x && std::abs(x->pan_rad + 0.3) < 1e-3 && std::abs(x->tilt_rad - 0.9) < 1e-3;
  }, 10.0));
  // History is time-ordered and interpolates between two samples closer than the gap limit
  // (polled until there are such; a loaded machine may space some further apart).
  const int64_t max_gap_ns = InterpolationOptions{}.max_gap_ns;
  int64_t between = 0;
  ASSERT_TRUE(WaitFor([&] {
    f.link->Poll(SteadyNowNs());
    const auto h = f.link->History();
    for (size_t i = 1; i < h.size(); ++i) {
      if (h[i].timestamp_ns - h[i - 1].timestamp_ns < max_gap_ns) {
        between = h[i - 1].timestamp_ns + (h[i].timestamp_ns - h[i - 1].timestamp_ns) / 2;
        return h.size() > 10;
      }
    }
    return false;
  }, 10.0));
  const auto h = f.link->History();
  for (size_t i = 1; i < h.size(); ++i) EXPECT_GE(h[i].timestamp_ns, h[i - 1].timestamp_ns);
  EXPECT_TRUE(f.link->AnglesAt(between).usable());
  EXPECT_TRUE(f.lines.empty());  // nothing to report when all is well
}

// One fault scenario: poll through the fault, check the state, the single log line and the
// absence of a pose; then clear the fault and check recovery with one more line. During the
// fault, Poll gets a synthetic clock advancing 1 ms per call: back-off is scheduled on it, so the
// number of attempts is exact however slow the machine.
void CheckFaultAndRecovery(ServerFault fault, HeadState expected_state) {
  SCOPED_TRACE(ServerFaultName(fault));
  Fixture f({}, fault == ServerFault::kSilent ? 100.0 : 2000.0);
  ASSERT_TRUE(f.RunUntil(HeadState::kOk, 10.0)) << f.link->last_error();
  f.lines.clear();
  const int64_t faults = f.link->num_faults();
  f.server->SetFault(fault);
  int64_t t = SteadyNowNs();
  ASSERT_TRUE(WaitFor([&] { return f.link->Poll(t += 1'000'000) != HeadState::kOk; }, 10.0));
  const int64_t first_failure = f.link->num_failed_attempts();
  for (int i = 0; i < 200; ++i) f.link->Poll(t += 1'000'000);  // 200 frames' worth of polls
  const HeadState during = f.link->State();
  EXPECT_EQ(during, expected_state) << HeadStateName(during);
  EXPECT_FALSE(f.link->LatestSample().has_value());
  EXPECT_EQ(f.link->num_faults(), faults + 1);
  ASSERT_EQ(f.lines.size(), 1u) << "a fault is logged once, not every poll";
  EXPECT_NE(f.lines[0].find("cam3"), std::string::npos) << f.lines[0];
  EXPECT_NE(f.lines[0].find("pose unknown"), std::string::npos) << f.lines[0];
  // Back-off 5, 10, 20, 40, 40, ... ms: retries at +5, 15, 35, 75, 115, 155, 195 ms.
  EXPECT_EQ(f.link->num_failed_attempts() - first_failure, 7);

  f.server->SetFault(ServerFault::kNone);
  ASSERT_TRUE(WaitFor([&] { return f.link->Poll(t += 1'000'000) == HeadState::kOk; }, 10.0))
      << f.link->last_error();
  ASSERT_TRUE(f.link->LatestSample().has_value());
  EXPECT_NEAR(f.link->LatestSample()->pan_rad, 0.1, 1e-3);
  ASSERT_EQ(f.lines.size(), 2u);
  EXPECT_NE(f.lines[1].find("known again"), std::string::npos) << f.lines[1];
  // Commands latched during the fault reach the driver after it returns.
  f.link->Command(0.6, 0.2);
  ASSERT_TRUE(WaitFor([&] {
    f.link->Poll(t += 1'000'000);
    return std::abs(f.server->target_rad(Axis::kPan) - 0.6) < 1e-4;
  }, 10.0));
}

TEST(HeadLink, DriverStopsAnswering) { CheckFaultAndRecovery(ServerFault::kSilent, HeadState::kReconnecting); }
TEST(HeadLink, DriverAnswersWithException) { CheckFaultAndRecovery(ServerFault::kException, HeadState::kUnknown); }
TEST(HeadLink, DriverDropsTheConnection) { CheckFaultAndRecovery(ServerFault::kDisconnect, HeadState::kReconnecting); }
TEST(HeadLink, DriverReturnsOutOfRangeAngle) { CheckFaultAndRecovery(ServerFault::kOutOfRange, HeadState::kUnknown); }

TEST(HeadLink, JointRangeBeyondTheMapIsAFault) {
  HeadLinkOptions o;
  o.min_tilt_rad = 0.6;  // the simulated head sits at 0.5
  Fixture f(o);
  EXPECT_EQ(f.link->Poll(SteadyNowNs()), HeadState::kUnknown);
  EXPECT_NE(f.link->last_error().find("joint range"), std::string::npos) << f.link->last_error();
  EXPECT_EQ(f.lines.size(), 1u);
}

// True once the server refuses connections (its thread has applied kDisconnect).
bool Refuses(const SimDriverServer& server) {
  return WaitFor([&] { return !DriverClient(ClientOptions(server), RegisterMap::Default()).Connect().ok(); },
                 10.0);
}

TEST(HeadLink, StartsWithTheDriverDownAndConnectsWhenItComesUp) {
  Fixture f;
  f.server->SetFault(ServerFault::kDisconnect);
  ASSERT_TRUE(Refuses(*f.server));
  f.Run(0.1);
  EXPECT_EQ(f.link->State(), HeadState::kReconnecting);
  EXPECT_EQ(f.lines.size(), 1u);
  f.server->SetFault(ServerFault::kNone);
  EXPECT_TRUE(f.RunUntil(HeadState::kOk, 10.0)) << f.link->last_error();
}

TEST(HeadLink, ShutdownHoldsThenDisables) {
  // Lock-step motors: "in the middle of the move" is an exact simulated time.
  Fixture f({}, 2000.0, /*realtime=*/false);
  ASSERT_TRUE(f.RunUntil(HeadState::kOk, 10.0));
  f.link->Command(-1.5, 0.5);  // a long move; shut down in the middle of it
  f.link->Poll(SteadyNowNs());
  ASSERT_NEAR(f.server->target_rad(Axis::kPan), -1.5, 1e-4);
  f.server->AdvanceTo(f.server->now_ns() + 150'000'000);
  const double mid = f.server->true_angle_rad(Axis::kPan);
  ASSERT_LT(mid, -0.2);
  ASSERT_GT(mid, -1.3);
  const Status s = f.link->Shutdown();
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_EQ(f.link->State(), HeadState::kShutdown);
  EXPECT_FALSE(f.server->enabled(Axis::kPan));
  EXPECT_FALSE(f.server->enabled(Axis::kTilt));
  // Held short of the commanded -1.5: the target became the measured angle mid-move.
  EXPECT_NEAR(f.server->target_rad(Axis::kPan), mid, 1e-3);
  f.server->AdvanceTo(f.server->now_ns() + 1'000'000'000);
  EXPECT_NEAR(f.server->true_angle_rad(Axis::kPan), mid, 0.05);
  EXPECT_EQ(f.link->Poll(SteadyNowNs()), HeadState::kShutdown);  // no more I/O
  ASSERT_FALSE(f.lines.empty());
  EXPECT_NE(f.lines.back().find("disabled"), std::string::npos) << f.lines.back();
}

TEST(HeadLink, ShutdownWithTheDriverDownReportsAndStillStops) {
  Fixture f;
  ASSERT_TRUE(f.RunUntil(HeadState::kOk, 10.0));
  f.server->SetFault(ServerFault::kDisconnect);
  ASSERT_TRUE(Refuses(*f.server));
  const Status s = f.link->Shutdown();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message.find("cam3"), std::string::npos) << s.message;
  EXPECT_EQ(f.link->State(), HeadState::kShutdown);
}

// ---- Drive state read back ----

bool Contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

TEST(HeadLink, RejectsBadDriveOptions) {
  auto server = StartServer();
  for (auto edit : {+[](HeadLinkOptions* o) { o->max_following_error_rad = 0; },
                    +[](HeadLinkOptions* o) { o->not_following_ms = -1; },
                    +[](HeadLinkOptions* o) { o->not_following_ms = NAN; },
                    +[](HeadLinkOptions* o) { o->enable_settle_ms = -5; }}) {
    HeadLinkOptions o;
    edit(&o);
    std::string why;
    EXPECT_FALSE(o.Check(&why));
    EXPECT_THROW(HeadLink("cam0", ClientOptions(*server), RegisterMap::Default(), o),
                 std::invalid_argument);
  }
  EXPECT_STREQ(DriveStateName(DriveState::kOk), "ok");
  EXPECT_STREQ(DriveStateName(DriveState::kDisabled), "disabled");
  EXPECT_STREQ(DriveStateName(DriveState::kAlarm), "alarm");
  EXPECT_STREQ(DriveStateName(DriveState::kNotFollowing), "not-following");
}

// Polls until the drive state is `want` (or 10 s pass).
bool PollUntilDrive(Fixture& f, DriveState want) {
  return WaitFor([&] {
    f.link->Poll(SteadyNowNs());
    return f.link->Drive() == want;
  }, 10.0);
}

TEST(HeadLink, AnAlarmShowsWithItsCodeKeepsThePoseAndIsNotClearedByTheLink) {
  Fixture f;
  EXPECT_EQ(f.link->Drive(), DriveState::kOk);  // no poll yet
  ASSERT_TRUE(f.RunUntil(HeadState::kOk, 10.0)) << f.link->last_error();
  f.server->SetAlarm(Axis::kTilt, 0x31);
  ASSERT_TRUE(PollUntilDrive(f, DriveState::kAlarm));
  EXPECT_EQ(f.link->drive_detail(), "tilt alarm 0x0031");
  EXPECT_EQ(f.link->State(), HeadState::kOk);  // the encoders answer: the pose is known
  EXPECT_TRUE(f.link->LatestSample().has_value());
  EXPECT_EQ(f.link->LatestSample()->tilt_alarm, 0x31);
  EXPECT_EQ(f.link->num_drive_faults(), 1);
  ASSERT_EQ(f.lines.size(), 1u);
  EXPECT_TRUE(Contains(f.lines[0], "cam3: drive alarm: tilt alarm 0x0031")) << f.lines[0];
  // Commands are latched, not written, while the drive is stopped.
  f.link->Command(0.4, 0.6);
  f.server->ClearAlarm(Axis::kTilt);
  ASSERT_TRUE(PollUntilDrive(f, DriveState::kDisabled));
  EXPECT_EQ(f.link->drive_detail(), "tilt servo off");
  ASSERT_EQ(f.lines.size(), 2u);
  EXPECT_TRUE(Contains(f.lines[1], "drive now disabled: tilt servo off")) << f.lines[1];
  f.Run(0.3);
  EXPECT_FALSE(f.server->enabled(Axis::kTilt)) << "the link must not clear a stop by itself";
  EXPECT_NEAR(f.server->target_rad(Axis::kPan), 0.1, 1e-3) << "no target goes to a stopped drive";
  EXPECT_EQ(f.link->num_drive_faults(), 1);
  EXPECT_EQ(f.lines.size(), 2u) << "logged once, not per poll";
  // The operator re-enables: the servos come on and the latched command goes out.
  f.link->RequestEnable();
  ASSERT_TRUE(PollUntilDrive(f, DriveState::kOk));
  EXPECT_TRUE(f.server->enabled(Axis::kTilt));
  EXPECT_TRUE(f.link->drive_detail().empty());
  ASSERT_TRUE(WaitFor([&] {
    f.link->Poll(SteadyNowNs());
    return std::abs(f.server->target_rad(Axis::kPan) - 0.4) < 1e-4;
  }, 10.0));
  ASSERT_EQ(f.lines.size(), 4u);
  EXPECT_TRUE(Contains(f.lines[2], "servos enabled on request")) << f.lines[2];
  EXPECT_TRUE(Contains(f.lines[3], "drive ok again")) << f.lines[3];
}

TEST(HeadLink, AnAlarmRefusesTheOperatorsReEnable) {
  Fixture f;
  ASSERT_TRUE(f.RunUntil(HeadState::kOk, 10.0)) << f.link->last_error();
  f.server->SetAlarm(Axis::kPan, 0x7);
  ASSERT_TRUE(PollUntilDrive(f, DriveState::kAlarm));
  f.link->RequestEnable();
  f.Run(0.1);
  EXPECT_EQ(f.link->Drive(), DriveState::kAlarm);
  EXPECT_FALSE(f.server->enabled(Axis::kPan));
}

// Another Modbus client (an operator's tool, a PLC) writes control = disable to the pan axis.
TEST(HeadLink, ADisableBySecondClientShowsAsDisabledAndSurvivesAReconnection) {
  Fixture f;
  ASSERT_TRUE(f.RunUntil(HeadState::kOk, 10.0)) << f.link->last_error();
  const RegisterMap map = RegisterMap::Default();
  auto write_control = [&](int value) {
    modbus_t* other = modbus_new_tcp("127.0.0.1", f.server->port());
    ASSERT_NE(other, nullptr);
    modbus_set_response_timeout(other, 5, 0);
    ASSERT_EQ(modbus_connect(other), 0) << modbus_strerror(errno);
    ASSERT_EQ(modbus_set_slave(other, 1), 0);  // the pan axis' unit id
    ASSERT_EQ(modbus_write_register(other, map.control.address, value), 1)
        << modbus_strerror(errno);
    modbus_close(other);
    modbus_free(other);
  };
  write_control(map.control_disable);

  ASSERT_TRUE(PollUntilDrive(f, DriveState::kDisabled));
  EXPECT_EQ(f.link->drive_detail(), "pan servo off");
  EXPECT_EQ(f.link->State(), HeadState::kOk);
  EXPECT_TRUE(f.link->LatestSample().has_value());
  EXPECT_EQ(f.link->num_drive_faults(), 1);
  ASSERT_EQ(f.lines.size(), 1u);
  EXPECT_TRUE(Contains(f.lines[0], "drive disabled: pan servo off")) << f.lines[0];
  EXPECT_TRUE(Contains(f.lines[0], "not re-enabled automatically")) << f.lines[0];
  // A reconnection (here: the connection dropped) does not clear the operator's stop.
  f.server->SetFault(ServerFault::kDisconnect);
  ASSERT_TRUE(WaitFor([&] { return f.link->Poll(SteadyNowNs()) != HeadState::kOk; }, 10.0));
  f.server->SetFault(ServerFault::kNone);
  ASSERT_TRUE(f.RunUntil(HeadState::kOk, 10.0)) << f.link->last_error();
  f.link->Command(0.5, 0.5);
  f.Run(0.1);
  EXPECT_FALSE(f.server->enabled(Axis::kPan));
  EXPECT_EQ(f.link->Drive(), DriveState::kDisabled);
  EXPECT_NEAR(f.server->target_rad(Axis::kPan), 0.1, 1e-3) << "no target goes to a stopped drive";
  // Whoever stopped it enables it again: the link aims it again.
  write_control(map.control_enable);
  ASSERT_TRUE(PollUntilDrive(f, DriveState::kOk));
  ASSERT_TRUE(WaitFor([&] {
    f.link->Poll(SteadyNowNs());
    return std::abs(f.server->target_rad(Axis::kPan) - 0.5) < 1e-4;
  }, 10.0));
  EXPECT_EQ(f.link->num_drive_faults(), 1);
}

TEST(HeadLink, ADriverThatResetsIsReconnectedAndReEnabled) {
  Fixture f;
  ASSERT_TRUE(f.RunUntil(HeadState::kOk, 10.0)) << f.link->last_error();
  f.link->Command(0.3, 0.4);
  ASSERT_TRUE(WaitFor([&] {
    f.link->Poll(SteadyNowNs());
    return std::abs(f.server->true_angle_rad(Axis::kPan) - 0.3) < 1e-3;
  }, 10.0));
  f.server->Reset(20.0);
  ASSERT_TRUE(WaitFor([&] {
    f.link->Poll(SteadyNowNs());
    return f.link->num_faults() == 1 && f.link->State() == HeadState::kOk &&
           f.server->enabled(Axis::kPan) && f.server->enabled(Axis::kTilt);
  }, 10.0)) << f.link->last_error();
  // A reset is a lost connection (pose unknown, then known again), not a drive fault: the link
  // re-enabled the driver it reconnected to and sent the latched target again.
  EXPECT_EQ(f.link->Drive(), DriveState::kOk) << f.link->drive_detail();
  EXPECT_EQ(f.link->num_drive_faults(), 0);
  EXPECT_NEAR(f.server->target_rad(Axis::kPan), 0.3, 1e-4);
  ASSERT_TRUE(f.link->LatestSample().has_value());
  ASSERT_EQ(f.lines.size(), 2u);
  EXPECT_TRUE(Contains(f.lines[0], "pose unknown")) << f.lines[0];
  EXPECT_TRUE(Contains(f.lines[1], "known again")) << f.lines[1];
}

TEST(HeadLink, AStuckAxisIsNotFollowingButASlewIsNot) {
  Fixture f;
  ASSERT_TRUE(f.RunUntil(HeadState::kOk, 10.0)) << f.link->last_error();
  // A long slew (1.6 rad, ~0.3 s): beyond the error bound most of the way, never a fault.
  f.link->Command(-1.5, 0.5);
  bool arrived = WaitFor([&] {
    f.link->Poll(SteadyNowNs());
    EXPECT_EQ(f.link->Drive(), DriveState::kOk) << f.link->drive_detail();
    return std::abs(f.server->true_angle_rad(Axis::kPan) + 1.5) < 1e-3;
  }, 10.0);
  ASSERT_TRUE(arrived);
  EXPECT_EQ(f.link->num_drive_faults(), 0);
  // Jammed, the same kind of move is not followed.
  f.server->SetStuck(Axis::kPan, true);
  f.link->Command(0.0, 0.5);
  ASSERT_TRUE(PollUntilDrive(f, DriveState::kNotFollowing));
  EXPECT_TRUE(Contains(f.link->drive_detail(), "pan not following: 1.")) << f.link->drive_detail();
  EXPECT_TRUE(Contains(f.link->drive_detail(), "rad off target for")) << f.link->drive_detail();
  EXPECT_EQ(f.link->State(), HeadState::kOk);
  EXPECT_EQ(f.link->num_drive_faults(), 1);
  ASSERT_EQ(f.lines.size(), 1u);
  EXPECT_TRUE(Contains(f.lines[0], "drive not-following")) << f.lines[0];
  EXPECT_FALSE(Contains(f.lines[0], "re-enabled")) << "not a stop: the servo stays on";
  // Released, it closes on its target and the fault ends.
  f.server->SetStuck(Axis::kPan, false);
  ASSERT_TRUE(PollUntilDrive(f, DriveState::kOk));
  ASSERT_EQ(f.lines.size(), 2u);
  EXPECT_TRUE(Contains(f.lines[1], "drive ok again")) << f.lines[1];
}

}  // namespace
}  // namespace ptm::hw

namespace ptm::hw {
namespace {

TEST(DriverClockSync, MapsTheSimulatedDriversLatchClock) {
  // The simulated driver's clock is its motor time since start, latched when it answers:
  // host = driver + constant. Through DriverClockSync, host - driver takes few distinct values
  // (it changes only when a shorter round trip arrives); from request midpoints it jitters with
  // every request.
  auto server = StartServer();
  DriverClient c(ClientOptions(*server, 5000.0), RegisterMap::Default());
  ASSERT_TRUE(c.Connect().ok());
  DriverClockSync sync((int64_t{1} << 32) * 1000 /* 32-bit us counter, ns */, 256);
  std::vector<int64_t> mapped, midpoint;
  for (int i = 0; i < 300; ++i) {
    AxisReading r;
    ASSERT_TRUE(c.ReadAxis(Axis::kPan, &r).ok());
    ASSERT_TRUE(r.has_driver_timestamp);
    sync.Add(r.host_timestamp_ns, r.request_duration_ns, r.driver_timestamp_ns);
    mapped.push_back(sync.ToHost(r.driver_timestamp_ns) - r.driver_timestamp_ns);
    midpoint.push_back(r.host_timestamp_ns - r.driver_timestamp_ns);
    // The latch lies inside the request: the mapping is never off by more than its bound.
    EXPECT_LE(std::llabs(sync.ToHost(r.driver_timestamp_ns) - r.host_timestamp_ns),
              r.request_duration_ns / 2 + sync.uncertainty_ns() + 2000);
  }
  auto distinct = [](std::vector<int64_t> v) {
    std::sort(v.begin(), v.end());
    return std::unique(v.begin(), v.end()) - v.begin();
  };
  EXPECT_GT(distinct(midpoint), 150);
  EXPECT_LT(3 * distinct(mapped), distinct(midpoint));
}

TEST(HeadLink, StampsSamplesWithTheDriversLatchClock) {
  // One pan request is answered, and latched, 200 ms late (the simulated driver sleeps before it
  // serves). Stamped with the driver's latch clock, the sample sits at the latch: the spacing of
  // the stamps is the driver's. A request midpoint would put it ~50 ms early (the pan midpoint
  // 100 ms before the latch, averaged with the tilt read after it).
  Fixture f;
  ASSERT_TRUE(f.RunUntil(HeadState::kOk, 10.0));
  f.Run(0.3);  // the clock mapping's window fills with ordinary round trips
  const size_t n = f.link->History().size();
  f.server->DelayReplies(1, 200.0);
  ASSERT_EQ(f.link->Poll(SteadyNowNs()), HeadState::kOk) << f.link->last_error();
  const auto h = f.link->History();
  ASSERT_EQ(h.size(), n + 1);
  const HeadSample& a = h[n - 1];
  const HeadSample& b = h[n];
  ASSERT_TRUE(b.has_driver_timestamp);
  const int64_t driver_spacing = b.driver_timestamp_ns - a.driver_timestamp_ns;
  EXPECT_GE(driver_spacing, 200'000'000);
  EXPECT_LT(std::llabs((b.timestamp_ns - a.timestamp_ns) - driver_spacing), 25'000'000);
}

// The position latch (header comment of head_link.h): armed in continuous mode on connecting,
// read on request, matched to its frame by the edge counter. The "frames" here are 10 s apart,
// so every reading is unambiguous by its timing whatever the load.
TEST(HeadLink, MatchesTheLatchToItsFrameByTheEdgeCount) {
  Fixture f;
  ASSERT_TRUE(f.link->latch_active());
  ASSERT_EQ(f.link->Poll(SteadyNowNs()), HeadState::kOk) << f.link->last_error();
  f.link->Command(-0.3, 0.9);
  const double count_rad = RegisterMap::Default().latch_position.scale;
  const int64_t period = 10'000'000'000;
  // Frame k: the strobe (if `edges` > 0, that many), the request, the read.
  auto frame = [&](int64_t k, int edges, double* pan, double* tilt) {
    int64_t t = 0;
    for (int e = 0; e < edges; ++e) {
      f.link->Poll(SteadyNowNs());  // the head moves on between edges
      t = SteadyNowNs();
      f.server->FireLatchInput(t);
    }
    if (edges > 0) {
      EXPECT_TRUE(f.server->TrueAnglesAt(t, pan, tilt));
    }
    f.link->RequestLatch(k, t, period);
  };
  double pan = NAN, tilt = NAN;
  auto serviced = [&](int64_t k) {
    f.link->ServiceLatch(SteadyNowNs());
    return f.link->LatchFor(k);
  };
  // Frame 0's reading is a candidate base only; frame 1's, one edge on, confirms it.
  frame(0, 1, &pan, &tilt);
  EXPECT_TRUE(f.link->latch_requested());
  EXPECT_EQ(f.link->LatchFor(0).outcome, LatchOutcome::kPending);
  EXPECT_EQ(serviced(0).outcome, LatchOutcome::kMissed);
  for (int64_t k = 1; k < 3; ++k) {
    frame(k, 1, &pan, &tilt);
    const LatchResult r = serviced(k);
    ASSERT_EQ(r.outcome, LatchOutcome::kOk) << "frame " << k;
    EXPECT_NEAR(r.pan_rad, pan, count_rad);
    EXPECT_NEAR(r.tilt_rad, tilt, count_rad);
  }
  // Frame 3's strobe never reaches the drive: the latch still holds frame 2's value, which
  // must not be taken for frame 3's.
  frame(3, 0, &pan, &tilt);
  EXPECT_EQ(serviced(3).outcome, LatchOutcome::kMissed);
  // Frame 4's edge is off the count by the lost one: missed, a candidate base; frame 5 confirms.
  frame(4, 1, &pan, &tilt);
  EXPECT_EQ(serviced(4).outcome, LatchOutcome::kMissed);
  frame(5, 1, &pan, &tilt);
  LatchResult r = serviced(5);
  ASSERT_EQ(r.outcome, LatchOutcome::kOk);
  EXPECT_NEAR(r.pan_rad, pan, count_rad);
  // Frames 6 and 7 requested before the link read either: one reading answers both, frame 7
  // with its value, frame 6 missed (its value overwritten by frame 7's edge).
  double pan6, tilt6;
  frame(6, 1, &pan6, &tilt6);
  frame(7, 1, &pan, &tilt);
  EXPECT_EQ(serviced(7).outcome, LatchOutcome::kOk);
  EXPECT_EQ(f.link->LatchFor(6).outcome, LatchOutcome::kMissed);
  EXPECT_NEAR(f.link->LatchFor(7).pan_rad, pan, count_rad);
  // A link that reads nothing (blocked on a silent driver) fails the oldest requests once
  // kMaxPending have queued up.
  for (int64_t k = 8; k < 8 + HeadLink::kMaxPending + 1; ++k) {
    f.link->RequestLatch(k, SteadyNowNs(), period);
  }
  EXPECT_EQ(f.link->LatchFor(8).outcome, LatchOutcome::kFailed);
  EXPECT_EQ(f.link->LatchFor(9).outcome, LatchOutcome::kPending);
  EXPECT_EQ(f.link->num_latched(), 4);
  EXPECT_EQ(f.link->num_latch_missed(), 4);
  EXPECT_EQ(f.link->num_latch_failed(), 1);
  // Without an edge counter the latch is not used (nothing matches a value to its frame).
  RegisterMap no_counter = RegisterMap::Default();
  no_counter.latch_count = RegisterField();
  HeadLink plain("cam4", ClientOptions(*f.server), no_counter);
  EXPECT_FALSE(plain.latch_active());
  HeadLinkOptions off;
  off.use_latch = false;
  HeadLink unused("cam5", ClientOptions(*f.server), RegisterMap::Default(), off);
  EXPECT_FALSE(unused.latch_active());
}

// A latch read that fails is the link's fault, as a failed poll: the frame's pose is unknown.
TEST(HeadLink, AFailedLatchReadFailsTheFrameAndTheLink) {
  Fixture f({}, 100.0);
  ASSERT_EQ(f.link->Poll(SteadyNowNs()), HeadState::kOk) << f.link->last_error();
  f.server->FireLatchInput(SteadyNowNs());
  f.server->SetFault(ServerFault::kSilent);
  f.link->RequestLatch(0, SteadyNowNs(), 10'000'000'000);
  f.link->ServiceLatch(SteadyNowNs());
  EXPECT_EQ(f.link->LatchFor(0).outcome, LatchOutcome::kFailed);
  EXPECT_NE(f.link->State(), HeadState::kOk);
  // While the link is down a request fails at once, without I/O.
  f.link->RequestLatch(1, SteadyNowNs(), 10'000'000'000);
  f.link->ServiceLatch(SteadyNowNs());
  EXPECT_EQ(f.link->LatchFor(1).outcome, LatchOutcome::kFailed);
  f.server->SetFault(ServerFault::kNone);
}

}  // namespace
}  // namespace ptm::hw

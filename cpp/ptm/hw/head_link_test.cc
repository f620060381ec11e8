// HeadLink's state machine against the simulated driver on loopback, through every fault.
#include "ptm/hw/head_link.h"

#include <gtest/gtest.h>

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

  // Normal tests use a generous response timeout (a loaded test machine must not fail them);
  // fault tests a short one, so that the back-off is exercised within their duration.
  explicit Fixture(HeadLinkOptions o = {}, double timeout_ms = 200.0) {
    SimDriverServerOptions so;
    so.initial_pan_rad = 0.1;
    so.initial_tilt_rad = 0.5;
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
  }, 3.0));
  // History is time-ordered and interpolates to the true angle.
  const auto h = f.link->History();
  ASSERT_GT(h.size(), 10u);
  for (size_t i = 1; i < h.size(); ++i) EXPECT_GE(h[i].timestamp_ns, h[i - 1].timestamp_ns);
  const auto a = f.link->AnglesAt(h[h.size() / 2].timestamp_ns + 100'000);
  EXPECT_TRUE(a.usable());
  EXPECT_TRUE(f.lines.empty());  // nothing to report when all is well
}

// One fault scenario: poll through the fault, check the state, the single log line and the
// absence of a pose; then clear the fault and check recovery with one more line.
void CheckFaultAndRecovery(ServerFault fault, HeadState expected_state) {
  SCOPED_TRACE(ServerFaultName(fault));
  Fixture f({}, 30.0);
  ASSERT_TRUE(f.RunUntil(HeadState::kOk, 1.0)) << f.link->last_error();
  f.server->SetFault(fault);
  ASSERT_TRUE(WaitFor([&] {
    const HeadState s = f.link->Poll(SteadyNowNs());
    return s != HeadState::kOk;
  }, 2.0));
  f.Run(0.4);  // many frames' worth of polls while the fault lasts
  const HeadState during = f.link->State();
  EXPECT_EQ(during, expected_state) << HeadStateName(during);
  EXPECT_FALSE(f.link->LatestSample().has_value());
  EXPECT_EQ(f.link->num_faults(), 1);
  ASSERT_EQ(f.lines.size(), 1u) << "a fault is logged once, not every poll";
  EXPECT_NE(f.lines[0].find("cam3"), std::string::npos) << f.lines[0];
  EXPECT_NE(f.lines[0].find("pose unknown"), std::string::npos) << f.lines[0];
  // Back-off: far fewer attempts than polls (0.4 s at 1 kHz, back-off capped at 40 ms).
  EXPECT_LT(f.link->num_failed_attempts(), 40);
  EXPECT_GE(f.link->num_failed_attempts(), 5);

  f.server->SetFault(ServerFault::kNone);
  ASSERT_TRUE(f.RunUntil(HeadState::kOk, 2.0)) << f.link->last_error();
  ASSERT_TRUE(f.link->LatestSample().has_value());
  EXPECT_NEAR(f.link->LatestSample()->pan_rad, 0.1, 1e-3);
  ASSERT_EQ(f.lines.size(), 2u);
  EXPECT_NE(f.lines[1].find("known again"), std::string::npos) << f.lines[1];
  // Commands latched during the fault reach the driver after it returns.
  f.link->Command(0.6, 0.2);
  ASSERT_TRUE(WaitFor([&] {
    f.link->Poll(SteadyNowNs());
    return std::abs(f.server->target_rad(Axis::kPan) - 0.6) < 1e-4;
  }, 1.0));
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

TEST(HeadLink, StartsWithTheDriverDownAndConnectsWhenItComesUp) {
  Fixture f;
  f.server->SetFault(ServerFault::kDisconnect);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  f.Run(0.1);
  EXPECT_EQ(f.link->State(), HeadState::kReconnecting);
  EXPECT_EQ(f.lines.size(), 1u);
  f.server->SetFault(ServerFault::kNone);
  EXPECT_TRUE(f.RunUntil(HeadState::kOk, 2.0)) << f.link->last_error();
}

TEST(HeadLink, ShutdownHoldsThenDisables) {
  Fixture f;
  ASSERT_TRUE(f.RunUntil(HeadState::kOk, 1.0));
  f.link->Command(-1.5, 0.5);  // a long move; shut down in the middle of it
  ASSERT_TRUE(WaitFor([&] {
    f.link->Poll(SteadyNowNs());
    return f.server->true_angle_rad(Axis::kPan) < -0.4;
  }, 2.0));
  const Status s = f.link->Shutdown();
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_EQ(f.link->State(), HeadState::kShutdown);
  EXPECT_FALSE(f.server->enabled(Axis::kPan));
  EXPECT_FALSE(f.server->enabled(Axis::kTilt));
  // Held short of the commanded -1.5: the target became the measured angle mid-move.
  const double held = f.server->target_rad(Axis::kPan);
  EXPECT_GT(held, -1.4);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_GT(f.server->true_angle_rad(Axis::kPan), -1.45);
  EXPECT_EQ(f.link->Poll(SteadyNowNs()), HeadState::kShutdown);  // no more I/O
  ASSERT_FALSE(f.lines.empty());
  EXPECT_NE(f.lines.back().find("disabled"), std::string::npos) << f.lines.back();
}

TEST(HeadLink, ShutdownWithTheDriverDownReportsAndStillStops) {
  Fixture f;
  ASSERT_TRUE(f.RunUntil(HeadState::kOk, 1.0));
  f.server->SetFault(ServerFault::kDisconnect);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const Status s = f.link->Shutdown();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message.find("cam3"), std::string::npos) << s.message;
  EXPECT_EQ(f.link->State(), HeadState::kShutdown);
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
  DriverClient c(ClientOptions(*server, 200.0), RegisterMap::Default());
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
  Fixture f;
  ASSERT_TRUE(f.RunUntil(HeadState::kOk, 1.0));
  f.Run(0.3);
  const auto h = f.link->History();
  ASSERT_GT(h.size(), 50u);
  // Sample spacing follows the driver's clock (to the offset updates and the pan-tilt read gap).
  std::vector<int64_t> dev;
  for (size_t i = 1; i < h.size(); ++i) {
    ASSERT_TRUE(h[i].has_driver_timestamp);
    dev.push_back(std::llabs((h[i].timestamp_ns - h[i - 1].timestamp_ns) -
                             (h[i].driver_timestamp_ns - h[i - 1].driver_timestamp_ns)));
  }
  std::nth_element(dev.begin(), dev.begin() + dev.size() / 2, dev.end());
  EXPECT_LT(dev[dev.size() / 2], 50'000);
}

}  // namespace
}  // namespace ptm::hw

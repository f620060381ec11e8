#include "ptm/hw/head_poller.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "ptm/hw/hw_testing.h"

namespace ptm::hw {
namespace {

using testing::ClientOptions;
using testing::StartServer;
using testing::WaitFor;

TEST(HeadPoller, SamplesEveryHeadAtTheRateAndCarriesCommands) {
  auto s0 = StartServer();
  auto s1 = StartServer();
  HeadLink l0("cam0", ClientOptions(*s0), RegisterMap::Default(), {}, [](const std::string&) {});
  HeadLink l1("cam1", ClientOptions(*s1), RegisterMap::Default(), {}, [](const std::string&) {});
  HeadPoller poller({&l0, &l1}, 500.0);
  poller.Start();
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  l1.Command(0.4, 0.2);  // from another thread while the poller runs
  ASSERT_TRUE(WaitFor([&] { return std::abs(s1->true_angle_rad(Axis::kPan) - 0.4) < 1e-3; }, 3.0));
  poller.Stop();
  EXPECT_FALSE(poller.running());
  const int64_t cycles = poller.num_cycles();
  EXPECT_GT(cycles, 100);
  for (const HeadLink* l : {&l0, &l1}) {
    const auto h = l->History();
    ASSERT_GT(h.size(), 100u);
    std::vector<int64_t> dt;
    for (size_t i = 1; i < h.size(); ++i) dt.push_back(h[i].timestamp_ns - h[i - 1].timestamp_ns);
    std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
    EXPECT_NEAR(dt[dt.size() / 2] * 1e-6, 2.0, 0.5) << "median sample spacing, ms";
  }
  // Stopped: no more polls.
  const int64_t polls = l0.num_polls();
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(l0.num_polls(), polls);
  EXPECT_EQ(poller.num_cycles(), cycles);
}

TEST(HeadPoller, AFaultyHeadDoesNotStallTheOthers) {
  auto s0 = StartServer();
  auto s1 = StartServer();
  HeadLink l0("cam0", ClientOptions(*s0, 20.0), RegisterMap::Default(), {}, [](const std::string&) {});
  HeadLink l1("cam1", ClientOptions(*s1, 20.0), RegisterMap::Default(), {}, [](const std::string&) {});
  HeadPoller poller({&l0, &l1}, 500.0);
  poller.Start();
  ASSERT_TRUE(WaitFor([&] { return l0.State() == HeadState::kOk && l1.State() == HeadState::kOk; }, 2.0));
  s0->SetFault(ServerFault::kSilent);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_NE(l0.State(), HeadState::kOk);
  EXPECT_EQ(l1.State(), HeadState::kOk);
  // cam1 keeps being sampled: back-off bounds the time lost to cam0's timeouts.
  const auto h = l1.History();
  int recent = 0;
  for (const auto& x : h) recent += x.timestamp_ns > SteadyNowNs() - 400'000'000;
  EXPECT_GT(recent, 50);  // of ~200 at 500 Hz; cam0 costs one 20 ms timeout per attempt
  poller.Stop();
  EXPECT_THROW(HeadPoller({nullptr}, 100.0), std::invalid_argument);
  EXPECT_THROW(HeadPoller({&l0}, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace ptm::hw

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
  // A timeout no loaded machine reaches: every poll succeeds and leaves one sample.
  HeadLink l0("cam0", ClientOptions(*s0, 5000.0), RegisterMap::Default(), {}, [](const std::string&) {});
  HeadLink l1("cam1", ClientOptions(*s1, 5000.0), RegisterMap::Default(), {}, [](const std::string&) {});
  HeadPoller poller({&l0, &l1}, 500.0);
  poller.Start();
  ASSERT_TRUE(WaitFor([&] { return poller.num_cycles() > 100; }, 10.0));
  l1.Command(0.4, 0.2);  // from another thread while the poller runs
  ASSERT_TRUE(WaitFor([&] { return std::abs(s1->true_angle_rad(Axis::kPan) - 0.4) < 1e-3; }, 10.0));
  poller.Stop();
  EXPECT_FALSE(poller.running());
  const int64_t cycles = poller.num_cycles();
  EXPECT_GT(cycles, 100);
  // Each link's history holds exactly the samples of its own cycles.
  EXPECT_EQ(static_cast<int64_t>(l0.History().size()), poller.link_cycles(0));
  EXPECT_EQ(static_cast<int64_t>(l1.History().size()), poller.link_cycles(1));
  EXPECT_EQ(cycles, std::min(poller.link_cycles(0), poller.link_cycles(1)));
  for (const HeadLink* l : {&l0, &l1}) {
    const auto h = l->History();
    ASSERT_GT(h.size(), 100u);
    std::vector<int64_t> dt;
    for (size_t i = 1; i < h.size(); ++i) dt.push_back(h[i].timestamp_ns - h[i - 1].timestamp_ns);
    std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
    // Never faster than the rate (a loaded machine only makes the spacing longer).
    EXPECT_GT(dt[dt.size() / 2] * 1e-6, 1.0) << "median sample spacing, ms";
  }
  // Stopped: no more polls.
  const int64_t polls = l0.num_polls();
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(l0.num_polls(), polls);
  EXPECT_EQ(poller.num_cycles(), cycles);
}

// A driver that stops answering blocks its own link for the whole response timeout (5 s here);
// meanwhile the other head is still sampled. Deterministic: the fault is seen to be pending
// (its request reached the server and no failure was counted yet) while cam1's samples grow.
TEST(HeadPoller, ASilentDriverDoesNotDelayTheOtherHeadsSamples) {
  auto s0 = StartServer();
  auto s1 = StartServer();
  HeadLink l0("cam0", ClientOptions(*s0, 5000.0), RegisterMap::Default(), {}, [](const std::string&) {});
  HeadLink l1("cam1", ClientOptions(*s1, 5000.0), RegisterMap::Default(), {}, [](const std::string&) {});
  HeadPoller poller({&l0, &l1}, 500.0);
  EXPECT_EQ(poller.num_links(), 2);
  poller.Start();
  ASSERT_TRUE(WaitFor([&] { return l0.State() == HeadState::kOk && l1.State() == HeadState::kOk; }, 10.0));
  s0->SetFault(ServerFault::kSilent);
  // A request counted from now on was dropped: cam0's thread then waits up to 5 s for an answer.
  const int64_t requests = s0->num_requests();
  ASSERT_TRUE(WaitFor([&] { return s0->num_requests() > requests; }, 10.0));
  const int64_t polls = l1.num_polls();
  ASSERT_TRUE(WaitFor([&] { return l1.num_polls() >= polls + 5 || l0.num_failed_attempts() > 0; }, 10.0));
  // On one shared thread cam1 could not be polled before cam0's request had failed.
  EXPECT_EQ(l0.num_failed_attempts(), 0) << "cam1 waited for cam0's timeout";
  EXPECT_GE(l1.num_polls(), polls + 5);
  EXPECT_EQ(l1.State(), HeadState::kOk);
  s0->Stop();  // closes cam0's connection: its pending request ends now, so Stop() does not wait
  poller.Stop();
  EXPECT_THROW(HeadPoller({nullptr}, 100.0), std::invalid_argument);
  EXPECT_THROW(HeadPoller({&l0}, 0.0), std::invalid_argument);
  EXPECT_THROW(poller.link_cycles(2), std::invalid_argument);
}

}  // namespace
}  // namespace ptm::hw

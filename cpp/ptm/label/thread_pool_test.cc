#include "ptm/label/thread_pool.h"

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace ptm::label {
namespace {

TEST(ThreadPool, EveryTaskRunsOnce) {
  for (int threads : {1, 2, 4}) {
    ThreadPool pool(threads);
    EXPECT_EQ(pool.num_threads(), threads);
    for (int round = 0; round < 200; ++round) {
      const int num = round % 37;
      std::vector<std::atomic<int>> hits(num);
      pool.ParallelFor(num, [&](int t, int w) {
        ASSERT_GE(w, 0);
        ASSERT_LT(w, threads);
        hits[t].fetch_add(1);
      });
      for (int t = 0; t < num; ++t) ASSERT_EQ(hits[t].load(), 1);
    }
  }
}

// Workers that spin, that sleep at once, and that are asleep when a loop comes (the pause is
// longer than the spin): every loop still runs each task once, its writes seen by the caller.
TEST(ThreadPool, SpinningSleepingAndWokenWorkers) {
  for (double spin_us : {0.0, 20.0, ThreadPool::kDefaultSpinUs}) {
    ThreadPool pool(3, spin_us);
    EXPECT_EQ(pool.spin_us(), spin_us);
    std::vector<int> out(16, -1);
    for (int round = 0; round < 600; ++round) {
      const int num = 2 + round % 15;
      pool.ParallelFor(num, [&](int t, int) { out[t] = 1000 * round + t; });
      for (int t = 0; t < num; ++t) ASSERT_EQ(out[t], 1000 * round + t) << "spin_us " << spin_us << " round " << round;
      if (round % 100 == 99) std::this_thread::sleep_for(std::chrono::microseconds(static_cast<int>(3 * spin_us) + 500));
    }
  }
}

}  // namespace
}  // namespace ptm::label

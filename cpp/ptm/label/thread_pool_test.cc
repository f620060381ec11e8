#include "ptm/label/thread_pool.h"

#include <atomic>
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

}  // namespace
}  // namespace ptm::label

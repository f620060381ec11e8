#include "ptm/studio/bounded_queue.h"

#include <thread>

#include <gtest/gtest.h>

namespace ptm::studio {
namespace {

TEST(BoundedQueue, TryPushRefusesWhenFullAndKeepsOrder) {
  BoundedQueue<int> q(2);
  int a = 1, b = 2, c = 3;
  EXPECT_TRUE(q.TryPush(a));
  EXPECT_TRUE(q.TryPush(b));
  EXPECT_FALSE(q.TryPush(c));
  EXPECT_EQ(q.size(), 2u);
  int out = 0;
  ASSERT_TRUE(q.Pop(&out));
  EXPECT_EQ(out, 1);
  ASSERT_TRUE(q.Pop(&out));
  EXPECT_EQ(out, 2);
}

TEST(BoundedQueue, DropOldestEvictsTheOldest) {
  BoundedQueue<int> q(2);
  EXPECT_EQ(q.PushDropOldest(1), 0);
  EXPECT_EQ(q.PushDropOldest(2), 0);
  EXPECT_EQ(q.PushDropOldest(3), 1);
  int out = 0;
  q.Pop(&out);
  EXPECT_EQ(out, 2);
}

TEST(BoundedQueue, PushWaitsForRoomAndCloseDrains) {
  BoundedQueue<int> q(1);
  ASSERT_TRUE(q.Push(1));
  std::thread producer([&] { EXPECT_TRUE(q.Push(2)); });  // blocks until the pop below
  int out = 0;
  ASSERT_TRUE(q.Pop(&out));
  EXPECT_EQ(out, 1);
  producer.join();
  q.Close();
  ASSERT_TRUE(q.Pop(&out));  // what was queued before Close still comes out
  EXPECT_EQ(out, 2);
  EXPECT_FALSE(q.Pop(&out));
  EXPECT_FALSE(q.Push(3));
}

TEST(BoundedQueue, PopForTimesOut) {
  BoundedQueue<int> q(4);
  int out = 0;
  EXPECT_FALSE(q.PopFor(&out, std::chrono::milliseconds(5)));
}

}  // namespace
}  // namespace ptm::studio

#include "server/event_hub.h"

#include <gtest/gtest.h>

namespace aibo::server {
namespace {

aibo::v1::Event ModeEvent(const std::string& mode) {
  aibo::v1::Event e;
  e.mutable_mode()->set_mode(mode);
  return e;
}

TEST(ServerEventHubTest, ASlowSubscriberLosesItsOwnOldestEventsAndIsTold) {
  EventHub hub(2);
  auto slow = hub.Subscribe(false, nullptr);
  auto fast = hub.Subscribe(false, nullptr);
  aibo::v1::Event got;
  hub.Publish(ModeEvent("a"));
  ASSERT_TRUE(fast->Pop(&got));
  hub.Publish(ModeEvent("b"));
  ASSERT_TRUE(fast->Pop(&got));
  hub.Publish(ModeEvent("c"));
  ASSERT_TRUE(fast->Pop(&got));
  EXPECT_EQ(got.dropped_before(), 0u);
  EXPECT_FALSE(fast->Pop(&got));

  ASSERT_TRUE(slow->Pop(&got));
  EXPECT_EQ(got.mode().mode(), "b");
  EXPECT_EQ(got.dropped_before(), 1u);
  ASSERT_TRUE(slow->Pop(&got));
  EXPECT_EQ(got.mode().mode(), "c");
  EXPECT_EQ(got.dropped_before(), 0u);
  EXPECT_EQ(hub.dropped_total(), 1u);
  EXPECT_EQ(slow->dropped_total(), 1u);
  EXPECT_EQ(fast->dropped_total(), 0u);
}

TEST(ServerEventHubTest, WakesOnlyAWaitingSubscriber) {
  EventHub hub(8);
  int wakes = 0;
  auto s = hub.Subscribe(false, [&] { ++wakes; });
  hub.Publish(ModeEvent("a"));
  hub.Publish(ModeEvent("b"));
  EXPECT_EQ(wakes, 1);
  aibo::v1::Event got;
  ASSERT_TRUE(s->Pop(&got));
  ASSERT_TRUE(s->Pop(&got));
  EXPECT_FALSE(s->Pop(&got));
  hub.Publish(ModeEvent("c"));
  EXPECT_EQ(wakes, 2);
}

TEST(ServerEventHubTest, SequenceNumbersIncreaseAndFramesCanBeSkipped) {
  EventHub hub(8);
  auto all = hub.Subscribe(false, nullptr);
  auto quiet = hub.Subscribe(true, nullptr);
  aibo::v1::Event frame;
  frame.mutable_frame()->set_seq(1);
  hub.Publish(frame);
  hub.Publish(ModeEvent("a"));
  aibo::v1::Event a, b, q;
  ASSERT_TRUE(all->Pop(&a));
  ASSERT_TRUE(all->Pop(&b));
  EXPECT_LT(a.seq(), b.seq());
  ASSERT_TRUE(quiet->Pop(&q));
  EXPECT_TRUE(q.has_mode());
  EXPECT_FALSE(quiet->Pop(&q));
  hub.Unsubscribe(all);
  EXPECT_EQ(hub.subscribers(), 1u);
}

}  // namespace
}  // namespace aibo::server

#include "server/event_hub.h"

#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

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

TEST(ServerEventHubTest, AQueueIsBoundedByBytesAndALargeEventStillGoesAlone) {
  EventHub hub(100, 4096);
  auto s = hub.Subscribe(false, nullptr);
  const std::string kilobyte(1000, 'm');
  for (int i = 0; i < 10; ++i) hub.Publish(ModeEvent(kilobyte));
  aibo::v1::Event got;
  ASSERT_TRUE(s->Pop(&got));
  int popped = 1;
  const uint64_t dropped = got.dropped_before();
  while (s->Pop(&got)) ++popped;
  // About 1 kB each: at most four fit in 4096 bytes; the rest were dropped.
  EXPECT_LE(popped, 4);
  EXPECT_GE(popped, 3);
  EXPECT_EQ(dropped + static_cast<uint64_t>(popped), 10u);
  EXPECT_FALSE(s->stalled());
  hub.Publish(ModeEvent(std::string(8192, 'l')));
  ASSERT_TRUE(s->Pop(&got));
  EXPECT_EQ(got.mode().mode().size(), 8192u);
}

TEST(ServerEventHubTest, ASubscriberThatTakesNothingWhileAWholeQueueIsDroppedIsStalled) {
  EventHub hub(4);
  int wakes = 0;
  auto stopped = hub.Subscribe(false, [&] { ++wakes; });
  auto reading = hub.Subscribe(false, nullptr);
  aibo::v1::Event got;
  for (int i = 0; i < 7; ++i) {
    hub.Publish(ModeEvent("e"));
    while (reading->Pop(&got)) {
    }
  }
  // Three dropped: not yet a whole queue.
  EXPECT_FALSE(stopped->stalled());
  hub.Publish(ModeEvent("e"));
  EXPECT_TRUE(stopped->stalled());
  EXPECT_FALSE(stopped->Pop(&got));  // its queue is freed
  EXPECT_EQ(wakes, 2);               // the first event, and once to end its stream
  EXPECT_EQ(hub.stalled_total(), 1u);
  EXPECT_EQ(hub.subscribers(), 1u);
  EXPECT_FALSE(reading->stalled());
  hub.Publish(ModeEvent("e"));
  EXPECT_FALSE(stopped->Pop(&got));
  ASSERT_TRUE(reading->Pop(&got));
}

// Generous: the suite runs on a loaded two-core machine.
constexpr auto kPatience = std::chrono::seconds(60);

TEST(ServerEventHubTest, ItsOwnThreadWakesTheSubscribersNotThePublisher) {
  EventHub hub(8, 1 << 20, EventHub::FanOut::kOwnThread);
  constexpr size_t kSubscribers = 50;
  std::mutex mu;
  std::condition_variable cv;
  std::vector<std::thread::id> woken_on;
  std::vector<std::shared_ptr<EventHub::Subscriber>> subscribers;
  for (size_t i = 0; i < kSubscribers; ++i) {
    subscribers.push_back(hub.Subscribe(false, [&] {
      std::lock_guard<std::mutex> lock(mu);
      woken_on.push_back(std::this_thread::get_id());
      cv.notify_all();
    }));
  }
  hub.Publish(ModeEvent("a"));
  {
    std::unique_lock<std::mutex> lock(mu);
    ASSERT_TRUE(
        cv.wait_for(lock, kPatience, [&] { return woken_on.size() == kSubscribers; }));
    for (const std::thread::id& id : woken_on) EXPECT_NE(id, std::this_thread::get_id());
  }
  for (const auto& s : subscribers) {
    aibo::v1::Event got;
    ASSERT_TRUE(s->Pop(&got));
    EXPECT_EQ(got.mode().mode(), "a");
    EXPECT_EQ(got.seq(), 1u);
  }
  EXPECT_EQ(hub.unsent(), 0u);
}

TEST(ServerEventHubTest, AWakeThatBlocksHoldsNeitherThePublisherNorUnboundedMemory) {
  constexpr size_t kCapacity = 4;
  constexpr int kEvents = 20;
  EventHub hub(kCapacity, 1 << 20, EventHub::FanOut::kOwnThread);
  std::mutex mu;
  std::condition_variable cv;
  bool blocked = false, released = false, wake_returned = false;
  auto stuck = hub.Subscribe(false, [&] {
    std::unique_lock<std::mutex> lock(mu);
    if (blocked) return;  // only its first wake blocks
    blocked = true;
    cv.notify_all();
    cv.wait_for(lock, kPatience, [&] { return released; });
    wake_returned = true;
  });
  auto reader = hub.Subscribe(false, nullptr);
  uint64_t received = 0, dropped = 0, last_seq = 0;
  auto read = [&] {
    aibo::v1::Event got;
    while (reader->Pop(&got)) {
      EXPECT_GT(got.seq(), last_seq);
      last_seq = got.seq();
      ++received;
      dropped += got.dropped_before();
    }
  };
  hub.Publish(ModeEvent("0"));
  {
    std::unique_lock<std::mutex> lock(mu);
    ASSERT_TRUE(cv.wait_for(lock, kPatience, [&] { return blocked; }));
  }
  // The fan-out thread is stuck in a wake: the publisher fans out itself.
  for (int i = 1; i < kEvents; ++i) {
    hub.Publish(ModeEvent(std::to_string(i)));
    EXPECT_LE(hub.unsent(), kCapacity);
    read();
  }
  {
    std::lock_guard<std::mutex> lock(mu);
    EXPECT_FALSE(wake_returned) << "a publish waited for a subscriber's wake";
    released = true;
    cv.notify_all();
  }
  // Every event reaches the reader or is counted as dropped, in order.
  const auto deadline = std::chrono::steady_clock::now() + kPatience;
  while (last_seq < static_cast<uint64_t>(kEvents) &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    read();
  }
  EXPECT_EQ(last_seq, static_cast<uint64_t>(kEvents));
  EXPECT_EQ(received + dropped, static_cast<uint64_t>(kEvents));
  EXPECT_TRUE(stuck->stalled());
}

TEST(ServerEventHubTest, ASubscriberGetsOnlyEventsPublishedAfterItSubscribed) {
  EventHub hub(8, 1 << 20, EventHub::FanOut::kOwnThread);
  auto first = hub.Subscribe(false, nullptr);
  for (int i = 0; i < 100; ++i) hub.Publish(ModeEvent("before"));
  auto later = hub.Subscribe(false, nullptr);
  hub.Publish(ModeEvent("after"));
  aibo::v1::Event got;
  const auto deadline = std::chrono::steady_clock::now() + kPatience;
  while (!later->Pop(&got) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_EQ(got.mode().mode(), "after");
  EXPECT_EQ(got.seq(), 101u);
  EXPECT_FALSE(later->Pop(&got));
}

}  // namespace
}  // namespace aibo::server

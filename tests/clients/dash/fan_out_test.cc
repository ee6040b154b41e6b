#include "clients/dash/fan_out.h"

#include <gtest/gtest.h>

#include <atomic>
#include <string>
#include <thread>
#include <vector>

namespace aibo::dash {
namespace {

std::vector<std::string> Drain(FanOut::Subscriber& s, std::vector<uint64_t>* dropped) {
  std::vector<std::string> out;
  FanOut::Message m;
  uint64_t d = 0;
  while (s.Pop(&m, &d)) {
    out.push_back(*m);
    dropped->push_back(d);
  }
  return out;
}

TEST(DashFanOutTest, EverySubscriberGetsEveryMessageInOrder) {
  FanOut fan;
  auto a = fan.Subscribe(10, nullptr);
  auto b = fan.Subscribe(10, nullptr);
  fan.Publish("one");
  fan.Publish("two");
  std::vector<uint64_t> da, db;
  EXPECT_EQ(Drain(*a, &da), (std::vector<std::string>{"one", "two"}));
  EXPECT_EQ(Drain(*b, &db), (std::vector<std::string>{"one", "two"}));
  EXPECT_EQ(da, (std::vector<uint64_t>{0, 0}));
}

TEST(DashFanOutTest, AFullQueueDropsItsOwnOldestAndSaysHowMany) {
  FanOut fan;
  auto slow = fan.Subscribe(2, nullptr);
  auto fast = fan.Subscribe(100, nullptr);
  for (int i = 0; i < 5; ++i) fan.Publish(std::to_string(i));
  std::vector<uint64_t> dropped;
  EXPECT_EQ(Drain(*slow, &dropped), (std::vector<std::string>{"3", "4"}));
  EXPECT_EQ(dropped, (std::vector<uint64_t>{3, 0}));
  EXPECT_EQ(slow->dropped_total(), 3u);
  std::vector<uint64_t> fast_dropped;
  EXPECT_EQ(Drain(*fast, &fast_dropped).size(), 5u);
  EXPECT_EQ(fast->dropped_total(), 0u);
}

TEST(DashFanOutTest, WakesOnlyAConsumerThatFoundItsQueueEmpty) {
  FanOut fan;
  std::atomic<int> wakes{0};
  auto s = fan.Subscribe(10, [&] { ++wakes; });
  fan.Publish("a");
  fan.Publish("b");  // not woken again: the consumer has not looked yet
  EXPECT_EQ(wakes.load(), 1);
  std::vector<uint64_t> d;
  EXPECT_EQ(Drain(*s, &d).size(), 2u);  // the last Pop finds it empty
  fan.Publish("c");
  EXPECT_EQ(wakes.load(), 2);
}

TEST(DashFanOutTest, UnsubscribedGetsNothingMore) {
  FanOut fan;
  auto s = fan.Subscribe(10, nullptr);
  EXPECT_EQ(fan.subscribers(), 1u);
  fan.Unsubscribe(s);
  fan.Unsubscribe(s);
  EXPECT_EQ(fan.subscribers(), 0u);
  fan.Publish("x");
  EXPECT_EQ(s->queued(), 0u);
}

TEST(DashFanOutTest, ConcurrentPublishersLoseNothingWithRoom) {
  FanOut fan;
  auto s = fan.Subscribe(100000, nullptr);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&fan] {
      for (int i = 0; i < 1000; ++i) fan.Publish("m");
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(s->queued(), 4000u);
  EXPECT_EQ(s->dropped_total(), 0u);
}

}  // namespace
}  // namespace aibo::dash

#include "common/mutex.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>
#include <vector>

namespace aibo {
namespace {

class Counter {
 public:
  void Add() EXCLUDES(mu_) {
    MutexLock lock(&mu_);
    ++count_;
    changed_.SignalAll();
  }
  // Waits until the count reaches `n`, at most `timeout`; false when it did not.
  bool AwaitAtLeast(int n, std::chrono::milliseconds timeout) EXCLUDES(mu_) {
    MutexLock lock(&mu_);
    return changed_.WaitFor(&mu_, timeout, [&]() REQUIRES(mu_) { return count_ >= n; });
  }
  int count() EXCLUDES(mu_) {
    MutexLock lock(&mu_);
    return count_;
  }

 private:
  Mutex mu_;
  CondVar changed_;
  int count_ GUARDED_BY(mu_) = 0;
};

TEST(MutexTest, GuardsACounterAcrossThreads) {
  Counter c;
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&c] {
      for (int i = 0; i < 10000; ++i) c.Add();
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(c.count(), 40000);
}

TEST(MutexTest, CondVarWakesAWaiterAndTimesOut) {
  Counter c;
  std::thread adder([&c] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    c.Add();
  });
  EXPECT_TRUE(c.AwaitAtLeast(1, std::chrono::seconds(30)));
  adder.join();
  EXPECT_FALSE(c.AwaitAtLeast(2, std::chrono::milliseconds(20)));
}

}  // namespace
}  // namespace aibo

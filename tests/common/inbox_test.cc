#include "common/inbox.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

namespace aibo {
namespace {

using std::chrono::milliseconds;

TEST(InboxTest, PopsInOrderAndTimesOutWhenEmpty) {
  Inbox<int> inbox;
  inbox.Push(1);
  inbox.Push(2);
  EXPECT_EQ(inbox.Pop(milliseconds(0)), 1);
  EXPECT_EQ(inbox.Pop(milliseconds(0)), 2);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(inbox.Pop(milliseconds(50)), std::nullopt);
  EXPECT_GE(std::chrono::steady_clock::now() - start, milliseconds(50));
}

TEST(InboxTest, WaitsForAnItemFromAnotherThread) {
  Inbox<int> inbox;
  std::thread filler([&] {
    std::this_thread::sleep_for(milliseconds(20));
    inbox.Push(7);
  });
  EXPECT_EQ(inbox.Pop(milliseconds(10000)), 7);
  filler.join();
}

TEST(InboxTest, WaitForDropsItemsBeforeTheMatch) {
  Inbox<int> inbox;
  for (int i = 1; i <= 4; ++i) inbox.Push(i);
  EXPECT_EQ(inbox.WaitFor([](const int& v) { return v % 2 == 0; }), 2);
  EXPECT_EQ(inbox.WaitFor([](const int& v) { return v > 3; }), 4);
  EXPECT_EQ(inbox.WaitFor([](const int&) { return true; }, milliseconds(20)),
            std::nullopt);
}

TEST(InboxTest, CloseEndsWaitsOnceDrained) {
  Inbox<int> inbox;
  inbox.Push(5);
  std::thread closer([&] {
    std::this_thread::sleep_for(milliseconds(20));
    inbox.Close();
  });
  EXPECT_EQ(inbox.Pop(milliseconds(10000)), 5);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(inbox.Pop(milliseconds(10000)), std::nullopt);
  EXPECT_EQ(inbox.WaitFor([](const int&) { return true; }), std::nullopt);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  closer.join();
}

}  // namespace
}  // namespace aibo

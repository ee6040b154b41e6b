#include "learning/q_table.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "learning/rng.h"

namespace aibo::learning {
namespace {

TEST(QTableTest, OnlyVisitedStatesExist) {
  QTable q(24, {.initial_value = 0.5f});
  EXPECT_EQ(q.num_states(), 0u);
  EXPECT_EQ(q.Find(42), nullptr);
  bool inserted = false;
  float* row = q.FindOrInsert(42, &inserted);
  EXPECT_TRUE(inserted);
  for (int a = 0; a < 24; ++a) EXPECT_EQ(row[a], 0.5f);
  row[3] = 2.0f;
  EXPECT_EQ(q.FindOrInsert(42, &inserted)[3], 2.0f);
  EXPECT_FALSE(inserted);
  EXPECT_EQ(q.num_states(), 1u);
  EXPECT_EQ(q.num_values(), 24u);
}

TEST(QTableTest, GrowthKeepsEveryRowAndChangesGeneration) {
  QTable q(13);
  const uint64_t g0 = q.generation();
  for (uint64_t k = 0; k < 200000; ++k)
    q.FindOrInsert(k * 7919)[k % 13] = static_cast<float>(k);
  EXPECT_NE(q.generation(), g0);
  EXPECT_EQ(q.num_states(), 200000u);
  for (uint64_t k = 0; k < 200000; ++k) {
    const float* row = q.Find(k * 7919);
    ASSERT_NE(row, nullptr) << k;
    ASSERT_EQ(row[k % 13], static_cast<float>(k));
  }
  EXPECT_EQ(q.Find(3), nullptr);
}

TEST(QTableTest, FingerprintAndEqualityIgnoreInsertionOrder) {
  QTable a(4), b(4, {.reserve_states = 5000});
  for (uint64_t k = 0; k < 1000; ++k) a.FindOrInsert(k)[k % 4] = 0.25f * k;
  for (uint64_t k = 1000; k-- > 0;) b.FindOrInsert(k)[k % 4] = 0.25f * k;
  EXPECT_TRUE(a.Equals(b));
  EXPECT_EQ(a.Fingerprint(), b.Fingerprint());
  b.FindMutable(17)[1] = 1e-7f;
  EXPECT_FALSE(a.Equals(b));
  EXPECT_NE(a.Fingerprint(), b.Fingerprint());
  QTable c = a;
  EXPECT_TRUE(c.Equals(a));
}

TEST(QTableTest, AtMostEightBytesPerStoredValueAtTwentyFourActions) {
  QTable q(24);
  Rng rng(7);
  for (size_t states : {4167u, 41667u, 416667u}) {
    while (q.num_states() < states) q.FindOrInsert(rng.Next());
    const double per_value = static_cast<double>(q.MemoryBytes()) / q.num_values();
    EXPECT_LE(per_value, 8.0) << states << " states";
  }
}

TEST(QTableTest, GrowthPastMaxBytesFailsAndLeavesTheTableAsItWas) {
  // 16 slots of 2 actions (21 bytes each) fit; growing to 24 does not.
  QTable q(2, {.max_bytes = 400});
  ASSERT_TRUE(q.status().ok());
  uint64_t k = 0;
  for (float* row; (row = q.FindOrInsert(k)) != nullptr; ++k) {
    row[1] = static_cast<float>(k + 1);
  }
  EXPECT_EQ(k, 14u);  // the 15th state needs the table to grow past 7/8 load
  EXPECT_EQ(q.num_states(), 14u);
  EXPECT_EQ(q.capacity(), 16u);
  EXPECT_TRUE(q.growth_failed());
  EXPECT_EQ(q.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(q.status().message().find("cannot grow past 14 states"), std::string::npos)
      << q.status().message();
  EXPECT_NE(q.status().message().find("limit 400"), std::string::npos);
  for (uint64_t i = 0; i < k; ++i) {
    ASSERT_NE(q.Find(i), nullptr) << i;
    EXPECT_EQ(q.Find(i)[1], static_cast<float>(i + 1));
  }
  bool inserted = true;
  EXPECT_EQ(q.FindOrInsert(1000, &inserted), nullptr);
  EXPECT_FALSE(inserted);
  EXPECT_NE(q.FindOrInsert(3), nullptr);  // a stored state needs no room
  const float values[2] = {1, 2};
  EXPECT_EQ(q.Put(1000, values).code(), StatusCode::kResourceExhausted);
  EXPECT_EQ(q.Reserve(100).code(), StatusCode::kResourceExhausted);
  q.Clear();
  EXPECT_TRUE(q.status().ok());
  EXPECT_TRUE(q.Put(1000, values).ok());
}

TEST(QTableTest, AnAllocationThatFailsIsReportedNotThrown) {
  QTable q(4);
  q.FindOrInsert(7)[2] = 3.0f;
  const size_t capacity = q.capacity();
  // ~3e16 bytes: more than any address space gives, so the allocation fails.
  const Status s = q.Reserve(size_t{1} << 50);
  EXPECT_EQ(s.code(), StatusCode::kResourceExhausted) << s.ToString();
  EXPECT_EQ(q.capacity(), capacity);
  EXPECT_FALSE(q.growth_failed());  // nothing was lost
  EXPECT_EQ(q.Find(7)[2], 3.0f);
  EXPECT_TRUE(q.Reserve(1000).ok());
  EXPECT_EQ(q.Find(7)[2], 3.0f);
}

}  // namespace
}  // namespace aibo::learning

#include "learning/q_table.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace aibo::learning

#include "learning/eligibility_traces.h"

#include <gtest/gtest.h>

#include <cmath>

namespace aibo::learning {
namespace {

TEST(EligibilityTracesTest, ReplacingTracesDecayAndReset) {
  QTable q(2);
  EligibilityTraces e({TraceKind::kReplacing, 1e-3f, 1000});
  const float d = 0.95f * 0.9f;
  e.Step(&q, 1, q.FindOrInsert(1), 0, d, 0.0f);
  e.Step(&q, 2, q.FindOrInsert(2), 1, d, 0.0f);
  EXPECT_FLOAT_EQ(e.Get(1, 0), d);
  EXPECT_FLOAT_EQ(e.Get(2, 1), 1.0f);
  e.Step(&q, 1, q.FindOrInsert(1), 0, d, 0.0f);  // revisit: replaced, not added
  EXPECT_FLOAT_EQ(e.Get(1, 0), 1.0f);
  EXPECT_FLOAT_EQ(e.Get(2, 1), d);
  EXPECT_EQ(e.size(), 2u);
}

TEST(EligibilityTracesTest, AccumulatingTracesAdd) {
  QTable q(2);
  EligibilityTraces e({TraceKind::kAccumulating, 1e-3f, 1000});
  e.Step(&q, 1, q.FindOrInsert(1), 0, 0.5f, 0.0f);
  e.Step(&q, 1, q.FindOrInsert(1), 0, 0.5f, 0.0f);
  EXPECT_FLOAT_EQ(e.Get(1, 0), 1.5f);
}

TEST(EligibilityTracesTest, UpdatesReachEveryLiveEntry) {
  QTable q(2);
  EligibilityTraces e;
  e.Step(&q, 1, q.FindOrInsert(1), 0, 0.5f, 0.0f);
  e.Step(&q, 2, q.FindOrInsert(2), 1, 0.5f, 0.2f);  // step = alpha * delta
  EXPECT_FLOAT_EQ(q.Find(2)[1], 0.2f);
  EXPECT_FLOAT_EQ(q.Find(1)[0], 0.1f);
  e.Apply(&q, 1.0f);
  EXPECT_FLOAT_EQ(q.Find(2)[1], 1.2f);
  EXPECT_FLOAT_EQ(q.Find(1)[0], 0.6f);
}

TEST(EligibilityTracesTest, EntriesBelowThresholdAreDropped) {
  QTable q(1);
  EligibilityTraces e({TraceKind::kReplacing, 1e-3f, 1000});
  const float d = 0.855f;
  for (StateKey k = 0; k < 200; ++k) e.Step(&q, k, q.FindOrInsert(k), 0, d, 0.0f);
  // 0.855^n >= 1e-3 for n <= 44: 45 live entries including the newest.
  EXPECT_EQ(e.size(), 45u);
  EXPECT_GE(e.entries().front().trace, 1e-3f);
}

TEST(EligibilityTracesTest, CapDropsTheOldest) {
  QTable q(1);
  EligibilityTraces e({TraceKind::kReplacing, 1e-9f, 10});
  for (StateKey k = 0; k < 50; ++k) e.Step(&q, k, q.FindOrInsert(k), 0, 0.99f, 0.0f);
  EXPECT_EQ(e.size(), 10u);
  EXPECT_EQ(e.Get(39, 0), 0.0f);
  EXPECT_GT(e.Get(40, 0), 0.0f);
}

TEST(EligibilityTracesTest, ZeroDecayCutsTheTrace) {
  QTable q(2);
  EligibilityTraces e;
  e.Step(&q, 1, q.FindOrInsert(1), 0, 0.9f, 0.0f);
  e.Step(&q, 2, q.FindOrInsert(2), 0, 0.9f, 0.0f);
  e.Step(&q, 3, q.FindOrInsert(3), 1, 0.0f, 0.0f);
  EXPECT_EQ(e.size(), 1u);
  EXPECT_EQ(e.Get(3, 1), 1.0f);
}

TEST(EligibilityTracesTest, RowsAreFoundAgainAfterTheTableGrows) {
  QTable q(1);
  EligibilityTraces e;
  e.Step(&q, 5, q.FindOrInsert(5), 0, 0.9f, 0.0f);
  for (StateKey k = 100; k < 10000; ++k) q.FindOrInsert(k);  // forces rehashes
  float* row = q.FindOrInsert(6);
  e.Step(&q, 6, row, 0, 0.9f, 1.0f);
  EXPECT_FLOAT_EQ(q.Find(5)[0], 0.9f);
  EXPECT_FLOAT_EQ(q.Find(6)[0], 1.0f);
}

}  // namespace
}  // namespace aibo::learning

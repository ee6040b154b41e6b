#include "learning/state_space.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <vector>

#include "learning/thesis_settings.h"

namespace aibo::learning {
namespace {

StateSpace SpaceOf(const LearnerConfig& c) {
  auto s = StateSpace::Create(c.sensors, c.actions, c.memory_length);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return std::move(s).value();
}

TEST(StateSpaceTest, ComplexityFiguresOfTheThesis) {
  // Figure 19, with three bins over six continuous sensors: 3^6 * 2 * 13^2 * 13.
  EXPECT_EQ(SpaceOf(LearningTestConfig()).Complexity(), 3203226.0);
  // Figure 21: 2 * 24^3 * 24.
  EXPECT_EQ(SpaceOf(BehaviourSequenceConfig()).Complexity(), 663552.0);
  // Figure 24: 48 * 4 * 24^2 * 24 (the figure counts a memory of two).
  EXPECT_EQ(SpaceOf(AndysTestConfig(2)).Complexity(), 2654208.0);
}

TEST(StateSpaceTest, MemoryIsPartOfTheKey) {
  StateSpace space = SpaceOf(BehaviourSequenceConfig());
  EXPECT_FALSE(space.hashed());
  ShortTermMemory m(3);
  const double ball[] = {1};
  auto k0 = space.Encode(ball, m);
  m.Push(space.actions().IndexOf(ActionId::kStandUp));
  auto k1 = space.Encode(ball, m);
  m.Push(space.actions().IndexOf(ActionId::kSearchPinkBall));
  auto k2 = space.Encode(ball, m);
  ASSERT_TRUE(k0.ok() && k1.ok() && k2.ok());
  EXPECT_NE(*k0, *k1);
  EXPECT_NE(*k1, *k2);

  std::vector<int> bins(1);
  ShortTermMemory decoded(3);
  ASSERT_TRUE(space.Decode(*k2, bins, &decoded).ok());
  EXPECT_EQ(bins[0], 1);
  EXPECT_EQ(decoded, m);
}

// Only keys that Key can produce decode: not one past the last state, not a
// memory with an empty slot newer than a full one.
TEST(StateSpaceTest, DecodeRefusesKeysThatNameNoState) {
  StateSpace space = SpaceOf(BehaviourSequenceConfig());  // 2 bins, memory 3 of 24
  std::vector<int> bins(1);
  ShortTermMemory m(3);
  // Digits: bin, then memory slots newest first, each 0 (empty) .. 24.
  const StateKey newest_empty_oldest_full = 0 + 2 * (0 + 25 * (0 + 25 * 5));
  Status gap = space.Decode(newest_empty_oldest_full, bins, &m);
  EXPECT_EQ(gap.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(gap.message(),
            "state key 6250 is no state: its memory has an empty slot "
            "newer than a full one");
  Status past = space.Decode(2 * 25 * 25 * 25, bins, &m);
  EXPECT_EQ(past.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(past.message(), "state key 31250 is past this state space's last state");
  const StateKey full = 1 + 2 * (3 + 25 * (2 + 25 * 1));
  ASSERT_TRUE(space.Decode(full, bins, &m).ok());
  EXPECT_EQ(space.Key(bins, m), full);
}

TEST(StateSpaceTest, EveryDistinctStateHasADistinctKey) {
  StateSpace space = SpaceOf(AndysTestConfig(2));
  std::set<StateKey> keys;
  const int n = space.actions().size();
  for (int ball = 0; ball < 2; ++ball) {
    for (int voice : {0, 37}) {
      for (double d : {150.0, 350.0, 550.0, 750.0}) {
        for (int a = -1; a < n; ++a) {
          ShortTermMemory m(2);
          if (a >= 0) m.Push(a);
          const double raw[] = {static_cast<double>(ball), 400, 0,
                                static_cast<double>(voice), d};
          auto k = space.Encode(raw, m);
          ASSERT_TRUE(k.ok());
          keys.insert(*k);
        }
      }
    }
  }
  EXPECT_EQ(keys.size(), 2u * 2 * 4 * (n + 1));
}

TEST(StateSpaceTest, ANeighbourDiffersInOneSensorsBinOnly) {
  StateSpace space = SpaceOf(AndysTestConfig());
  ShortTermMemory m(3);
  m.Push(space.actions().IndexOf(ActionId::kSitDown));
  std::vector<int> bins(space.num_sensors(), 1);
  const StateKey key = space.Key(bins, m);
  for (int i = 0; i < space.num_sensors(); ++i) {
    const int radix = space.sensor(i).discretizer.radix();
    for (int delta : {-1, 1}) {
      std::optional<StateKey> n = space.Neighbour(key, i, delta);
      if (1 + delta >= radix) {
        EXPECT_FALSE(n.has_value()) << space.sensor(i).name;
        continue;
      }
      ASSERT_TRUE(n.has_value()) << space.sensor(i).name;
      std::vector<int> got(space.num_sensors());
      ShortTermMemory memory(3);
      ASSERT_TRUE(space.Decode(*n, got, &memory).ok());
      std::vector<int> want = bins;
      want[i] += delta;
      EXPECT_EQ(got, want) << space.sensor(i).name;
      EXPECT_EQ(memory.at(0), m.at(0));
    }
  }
  bins.assign(space.num_sensors(), 0);
  EXPECT_FALSE(space.Neighbour(space.Key(bins, m), 0, -1).has_value());
}

TEST(StateSpaceTest, BallSensorsAreMaskedWhileNoBallIsSeen) {
  StateSpace space = SpaceOf(AndysTestConfig());
  std::vector<int> bins(5);
  // No ball: distance and angle read their preset bins, whatever the values say.
  const double no_ball[] = {0, 40, -20, 0, 500};
  ASSERT_TRUE(space.Discretize(no_ball, bins).ok());
  EXPECT_EQ(bins[1], 3);
  EXPECT_EQ(bins[2], 1);
  EXPECT_EQ(space.clamped(1), 0u);  // masked values are not read, so not clamped
  const double ball[] = {1, 20, -20, 0, 500};
  ASSERT_TRUE(space.Discretize(ball, bins).ok());
  EXPECT_EQ(bins[1], 0);
  EXPECT_EQ(bins[2], 0);
  EXPECT_EQ(space.clamped(1), 1u);  // 20 mm is below the 33 mm the sensor reports
}

TEST(StateSpaceTest, ClampsAreCountedPerSensor) {
  StateSpace space = SpaceOf(AndysTestConfig());
  std::vector<int> bins(5);
  const double far[] = {0, 0, 0, 0, 2000};
  ASSERT_TRUE(space.Discretize(far, bins).ok());
  ASSERT_TRUE(space.Discretize(far, bins).ok());
  EXPECT_EQ(bins[4], 3);
  EXPECT_EQ(space.clamped(4), 2u);
  EXPECT_EQ(space.clamped(0), 0u);
}

TEST(StateSpaceTest, NanAndMissingSensorsAreErrorsNamingTheSensor) {
  StateSpace space = SpaceOf(AndysTestConfig());
  std::vector<int> bins(5);
  const double nan_distance[] = {0, 0, 0, 0, std::nan("")};
  Status s = space.Discretize(nan_distance, bins);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("'Distance'"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("NaN"), std::string::npos);

  SensorFrame frame = {{"Pink_Ball", 1},
                       {"Pink_Ball_D", 300},
                       {"AU_Voice_ID", 0},
                       {"Distance", 200},
                       {"Brightness", 120}};
  auto values = space.ValuesFromFrame(frame);
  ASSERT_FALSE(values.ok());
  EXPECT_NE(values.status().message().find("'Pink_Ball_H'"), std::string::npos);
  frame.push_back({"Pink_Ball_H", 3});
  EXPECT_TRUE(space.ValuesFromFrame(frame).ok());
}

TEST(StateSpaceTest, BadLayoutsAreRefused) {
  LearnerConfig c = AndysTestConfig();
  EXPECT_FALSE(StateSpace::Create(c.sensors, c.actions, 11).ok());
  auto dup = c.sensors;
  dup.push_back(dup[0]);
  EXPECT_FALSE(StateSpace::Create(dup, c.actions, 3).ok());
  auto bad_gate = c.sensors;
  bad_gate[1].mask->gate = "Nope";
  auto s = StateSpace::Create(bad_gate, c.actions, 3);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("Nope"), std::string::npos);
}

TEST(StateSpaceTest, HugeSpacesHashTheirKeys) {
  std::vector<SensorSpec> sensors;
  for (int i = 0; i < 6; ++i) {
    sensors.push_back(
        {"S" + std::to_string(i), *Discretizer::EqualWidth(0, 1, 60000), {}});
  }
  auto space = StateSpace::Create(sensors, ActionSet(), 10);
  ASSERT_TRUE(space.ok());
  EXPECT_TRUE(space->hashed());
  std::set<StateKey> keys;
  ShortTermMemory m(10);
  for (int i = 0; i < 20000; ++i) {
    const double v = i / 20000.0;
    const double raw[] = {v, 1 - v, v, v, 1 - v, v};
    m.Push(i % 24);
    auto k = space->Encode(raw, m);
    ASSERT_TRUE(k.ok());
    keys.insert(*k);
  }
  EXPECT_EQ(keys.size(), 20000u);
  EXPECT_EQ(space->collisions(), 0u);
  std::vector<int> bins(6);
  EXPECT_EQ(space->Decode(*keys.begin(), bins, &m).code(),
            StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace aibo::learning

#include "clients/teacher/policy_choice.h"

#include <gtest/gtest.h>

#include <vector>

namespace aibo::teacher {
namespace {

TEST(PolicyChoiceTest, ChoicesAreClassifiedByTheProbabilities) {
  const std::vector<float> flat(24, 1.0f / 24);
  EXPECT_EQ(ClassifyChoice(flat, 5), PolicyChoice::kNoPreference);
  std::vector<float> leaning = flat;
  leaning[3] += 0.01f;
  leaning[4] -= 0.01f;
  EXPECT_EQ(ClassifyChoice(leaning, 3), PolicyChoice::kBest);
  EXPECT_EQ(ClassifyChoice(leaning, 4), PolicyChoice::kExploring);
  EXPECT_EQ(ClassifyChoice(leaning, 0), PolicyChoice::kExploring);
  // Two best actions: either is a best choice.
  const std::vector<float> tie = {0.45f, 0.45f, 0.1f};
  EXPECT_EQ(ClassifyChoice(tie, 1), PolicyChoice::kBest);
  EXPECT_EQ(ClassifyChoice({}, 0), PolicyChoice::kUnknown);  // a person's command
  EXPECT_EQ(ClassifyChoice(tie, 3), PolicyChoice::kUnknown);
  EXPECT_EQ(ClassifyChoice(tie, -1), PolicyChoice::kUnknown);
}

}  // namespace
}  // namespace aibo::teacher

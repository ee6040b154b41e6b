// Condition: a test over what the robot senses, written in scenario files as
// comparisons of R-CODE variables joined by `and` / `or` (and binding tighter),
// each optionally preceded by `not`:
//   "Pink_Ball == 1 and Pink_Ball_D < 300"     "not Pink_Ball"     "AU_Voice_ID == 37"
// A bare variable is true when it is non-zero. Operators: == != < <= > >=.
// A variable missing from the senses makes its comparison false.
// Values are immutable after Parse; Holds is safe from any thread.
#ifndef AIBO_CLIENTS_TEACHER_CONDITION_H_
#define AIBO_CLIENTS_TEACHER_CONDITION_H_

#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"

namespace aibo::teacher {

// One sensor frame by variable name.
using Senses = std::map<std::string, double>;

class Condition {
 public:
  // The always-true condition.
  Condition() = default;
  // INVALID_ARGUMENT saying what is wrong and where in `text`; unknown
  // variable names (not R-CODE variables the robot reports) are refused.
  static StatusOr<Condition> Parse(std::string_view text);

  bool Holds(const Senses& senses) const;
  const std::string& text() const { return text_; }

 private:
  enum class Op { kEq, kNe, kLt, kLe, kGt, kGe, kTrue };
  struct Term {
    std::string variable;
    Op op = Op::kTrue;
    double value = 0.0;
    bool negated = false;
  };
  std::string text_;
  std::vector<std::vector<Term>> any_of_;  // or of ands; empty: always true
};

// The R-CODE variables a frame can carry (RCODE.md).
const std::vector<std::string>& KnownVariables();

}  // namespace aibo::teacher

#endif  // AIBO_CLIENTS_TEACHER_CONDITION_H_

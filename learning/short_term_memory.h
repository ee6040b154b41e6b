// ShortTermMemory: the FIFO of the robot's last M actions (thesis section 3.3.2),
// part of the state so that sequences of actions can be learnt.
//
// Holds action column indices (ActionSet::IndexOf), newest first. Slots not yet
// filled in this episode are empty (-1). A plain value; one owner at a time.
#ifndef AIBO_LEARNING_SHORT_TERM_MEMORY_H_
#define AIBO_LEARNING_SHORT_TERM_MEMORY_H_

#include <array>
#include <cstdint>

namespace aibo::learning {

class ShortTermMemory {
 public:
  static constexpr int kMaxLength = 10;

  // REQUIRES: 0 <= length <= kMaxLength.
  explicit ShortTermMemory(int length = 0) : length_(length) { slots_.fill(-1); }

  int length() const { return length_; }
  // Action index `age` steps back (0 = the last action), or -1 when empty.
  int at(int age) const { return slots_[age]; }

  // Remembers `action_index` as the newest action; the oldest falls out.
  void Push(int action_index) {
    if (length_ == 0) return;
    for (int i = length_ - 1; i > 0; --i) slots_[i] = slots_[i - 1];
    slots_[0] = static_cast<int8_t>(action_index);
  }
  void Clear() { slots_.fill(-1); }

  friend bool operator==(const ShortTermMemory& a, const ShortTermMemory& b) {
    return a.length_ == b.length_ && a.slots_ == b.slots_;
  }

 private:
  int length_;
  std::array<int8_t, kMaxLength> slots_;
};

}  // namespace aibo::learning

#endif  // AIBO_LEARNING_SHORT_TERM_MEMORY_H_

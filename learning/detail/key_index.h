// KeyIndex: numbers state keys densely (0, 1, 2... in order of first sight), an
// open-addressing table with linear probing, for the Dreamer's flattening of
// 10^6 frames where std::unordered_map's node per key dominated the time.
// A plain value; one owner.
#ifndef AIBO_LEARNING_DETAIL_KEY_INDEX_H_
#define AIBO_LEARNING_DETAIL_KEY_INDEX_H_

#include <cstdint>
#include <vector>

#include "learning/detail/hash.h"

namespace aibo::learning::detail {

class KeyIndex {
 public:
  size_t size() const { return size_; }

  bool Contains(uint64_t key) const {
    if (size_ == 0) return false;
    for (size_t i = Home(key);; i = (i + 1) & mask_) {
      if (numbers_[i] == kEmpty) return false;
      if (keys_[i] == key) return true;
    }
  }

  // The number of `key`, giving it the next number (size() before the call)
  // when it is new; *inserted says which.
  uint32_t Insert(uint64_t key, bool* inserted) {
    if ((size_ + 1) * 2 > keys_.size()) Grow();
    for (size_t i = Home(key);; i = (i + 1) & mask_) {
      if (numbers_[i] == kEmpty) {
        keys_[i] = key;
        numbers_[i] = static_cast<uint32_t>(size_++);
        *inserted = true;
        return numbers_[i];
      }
      if (keys_[i] == key) {
        *inserted = false;
        return numbers_[i];
      }
    }
  }

 private:
  static constexpr uint32_t kEmpty = ~uint32_t{0};

  size_t Home(uint64_t key) const { return static_cast<size_t>(Mix64(key)) & mask_; }
  void Grow() {
    std::vector<uint64_t> keys = std::move(keys_);
    std::vector<uint32_t> numbers = std::move(numbers_);
    const size_t capacity = keys.empty() ? 1024 : keys.size() * 2;
    keys_.assign(capacity, 0);
    numbers_.assign(capacity, kEmpty);
    mask_ = capacity - 1;
    for (size_t j = 0; j < keys.size(); ++j) {
      if (numbers[j] == kEmpty) continue;
      size_t i = Home(keys[j]);
      while (numbers_[i] != kEmpty) i = (i + 1) & mask_;
      keys_[i] = keys[j];
      numbers_[i] = numbers[j];
    }
  }

  std::vector<uint64_t> keys_;
  std::vector<uint32_t> numbers_;
  size_t mask_ = 0;
  size_t size_ = 0;
};

}  // namespace aibo::learning::detail

#endif  // AIBO_LEARNING_DETAIL_KEY_INDEX_H_

// QTable: the sparse table of action values Q(s, a) (the thesis's "Brain").
//
// Only visited states take memory. Each state owns one contiguous row of |A|
// floats stored inline next to its key and a 32-bit word of marks (the learner
// flags reward states there, so the reward look-up of a state without entries
// costs nothing), so a look-up touches one place in memory; a one-byte tag per
// slot (kept in a separate, cache-resident array) makes probing cheap. Open
// addressing, linear probing, grows by 1.5x at 7/8 load: about 5-7.8 bytes per
// stored value at 24 actions.
//
// Row pointers stay valid until the next insertion that grows the table;
// generation() changes exactly then. Growth that cannot be allocated (or would
// pass Options::max_bytes) leaves the table as it was and reports it: a null
// row from FindOrInsert (and status() RESOURCE_EXHAUSTED from then on),
// RESOURCE_EXHAUSTED from Reserve and Put. Copying a
// table allocates as std::vector does (std::bad_alloc when memory is out).
// Not thread-safe: one owner (the brain strand); readers get a copy.
#ifndef AIBO_LEARNING_Q_TABLE_H_
#define AIBO_LEARNING_Q_TABLE_H_

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>

#include "common/status.h"
#include "learning/detail/hash.h"
#include "learning/detail/uint128.h"

namespace aibo::learning {

using StateKey = uint64_t;

class QTable {
 public:
  struct Options {
    float initial_value = 0.0f;  // Q of a state-action pair never updated
    size_t reserve_states = 0;   // capacity to allocate up front
    // Growth past this many bytes of arrays (MemoryBytes()) fails; 0: no limit.
    // The first 16 slots are always allocated.
    size_t max_bytes = 0;
  };

  // REQUIRES: 1 <= num_actions <= 64.
  explicit QTable(int num_actions) : QTable(num_actions, Options{}) {}
  QTable(int num_actions, Options options);
  QTable(const QTable& other);
  QTable& operator=(const QTable& other);
  QTable(QTable&&) noexcept = default;
  QTable& operator=(QTable&&) noexcept = default;

  const Options& options() const { return options_; }
  int num_actions() const { return num_actions_; }
  float initial_value() const { return options_.initial_value; }
  size_t num_states() const { return size_; }
  size_t num_values() const { return size_ * num_actions_; }
  size_t capacity() const { return capacity_; }
  // Bytes held by the table's arrays.
  size_t MemoryBytes() const { return capacity_ * (stride_ * sizeof(float) + 1); }
  uint64_t generation() const { return generation_; }
  // True once an insertion failed because the table could not grow (until
  // Clear); status() is then RESOURCE_EXHAUSTED saying how far it got.
  bool growth_failed() const { return growth_failed_; }
  Status status() const;

  // Q(s, .) for a visited state, or nullptr.
  const float* Find(StateKey key) const {
    return const_cast<QTable*>(this)->FindMutable(key);
  }
  float* FindMutable(StateKey key);
  // Q(s, .), creating the row filled with the initial value when s is new;
  // nullptr (and the table unchanged) when s is new and the table cannot grow.
  float* FindOrInsert(StateKey key, bool* inserted = nullptr);
  // The marks word stored beside a row (0 for a new row). REQUIRES: row came
  // from this table and is still valid.
  static uint32_t Marks(const float* row) {
    uint32_t m;
    std::memcpy(&m, row - 1, sizeof m);
    return m;
  }
  static void SetMarks(float* row, uint32_t marks) {
    std::memcpy(row - 1, &marks, sizeof marks);
  }

  // Sets a whole row (snapshot loading). REQUIRES: values has num_actions() floats.
  // RESOURCE_EXHAUSTED when the table cannot grow to hold it.
  Status Put(StateKey key, const float* values);
  void Clear();
  // Makes room for `states` states; RESOURCE_EXHAUSTED (table unchanged) when
  // that much cannot be allocated.
  Status Reserve(size_t states);

  // Calls f(key, row) for every visited state, in slot order.
  template <typename F>
  void ForEach(F&& f) const {
    for (size_t i = 0; i < capacity_; ++i) {
      if (tags_[i] != 0) f(SlotKey(i), SlotRow(i));
    }
  }

  // A hash of the contents that does not depend on insertion order or capacity:
  // two tables with the same keys and bit-identical rows have the same value.
  uint64_t Fingerprint() const;
  // Same keys and bit-identical rows.
  bool Equals(const QTable& other) const;

 private:
  static uint64_t Hash(StateKey key) { return detail::Mix64(key); }
  static uint8_t Tag(uint64_t h) { return static_cast<uint8_t>((h >> 57) | 0x80); }
  size_t Home(uint64_t h) const {
    return static_cast<size_t>(detail::MulHigh(h, capacity_));
  }
  float* Slot(size_t i) const { return data_.get() + i * stride_; }
  StateKey SlotKey(size_t i) const {
    StateKey k;
    std::memcpy(&k, Slot(i), sizeof k);
    return k;
  }
  float* SlotRow(size_t i) const { return Slot(i) + 3; }
  // False, leaving the table as it was, when the arrays cannot be allocated.
  bool Rehash(size_t new_capacity);
  std::string LimitText() const;

  int num_actions_;
  size_t stride_;  // 4-byte words per slot: 2 for the key, 1 for marks, then the row
  Options options_;
  size_t capacity_ = 0;
  size_t size_ = 0;
  size_t grow_at_ = 0;
  uint64_t generation_ = 0;
  bool growth_failed_ = false;
  std::unique_ptr<uint8_t[]> tags_;
  struct FreeSlots {
    void operator()(float* p) const;
  };
  // Slot storage; large tables ask for transparent huge pages, since a random
  // state look-up in a table of 10^7 values otherwise also misses the TLB.
  // nullptr when it cannot be allocated.
  static float* AllocateSlots(size_t floats);
  std::unique_ptr<float[], FreeSlots> data_;
};

}  // namespace aibo::learning

#endif  // AIBO_LEARNING_Q_TABLE_H_

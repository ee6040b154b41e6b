#include "learning/q_table.h"

#include <sys/mman.h>

#include <algorithm>
#include <cassert>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <string>
#include <utility>
#include <vector>

namespace aibo::learning {
namespace {
constexpr size_t kMinCapacity = 16;
// Grow when size reaches 7/8 of capacity.
size_t GrowAt(size_t capacity) { return capacity - capacity / 8; }
}  // namespace

QTable::QTable(int num_actions, Options options)
    : num_actions_(num_actions), stride_(3 + num_actions), options_(options) {
  assert(num_actions >= 1 && num_actions <= 64);
  // A reservation that cannot be had leaves growth to find out what can; a
  // process that cannot allocate 16 slots has nothing sensible left to do.
  if (!Rehash(std::max(kMinCapacity,
                       options.reserve_states + options.reserve_states / 7 + 1)) &&
      !Rehash(kMinCapacity)) {
    std::abort();
  }
}

QTable::QTable(const QTable& other)
    : num_actions_(other.num_actions_), stride_(other.stride_), options_(other.options_) {
  *this = other;
}

QTable& QTable::operator=(const QTable& other) {
  if (this == &other) return *this;
  num_actions_ = other.num_actions_;
  stride_ = other.stride_;
  options_ = other.options_;
  capacity_ = other.capacity_;
  size_ = other.size_;
  grow_at_ = other.grow_at_;
  growth_failed_ = other.growth_failed_;
  ++generation_;
  tags_.reset(new uint8_t[capacity_]);
  data_.reset(AllocateSlots(capacity_ * stride_));
  if (data_ == nullptr) throw std::bad_alloc();
  std::memcpy(tags_.get(), other.tags_.get(), capacity_);
  for (size_t i = 0; i < capacity_; ++i) {
    if (tags_[i] != 0) std::memcpy(Slot(i), other.Slot(i), stride_ * sizeof(float));
  }
  return *this;
}

float* QTable::FindMutable(StateKey key) {
  const uint64_t h = Hash(key);
  const uint8_t tag = Tag(h);
  size_t i = Home(h);
  while (true) {
    const uint8_t t = tags_[i];
    if (t == 0) return nullptr;
    if (t == tag && SlotKey(i) == key) return SlotRow(i);
    if (++i == capacity_) i = 0;
  }
}

float* QTable::FindOrInsert(StateKey key, bool* inserted) {
  const uint64_t h = Hash(key);
  const uint8_t tag = Tag(h);
  size_t i = Home(h);
  while (true) {
    const uint8_t t = tags_[i];
    if (t == 0) break;
    if (t == tag && SlotKey(i) == key) {
      if (inserted) *inserted = false;
      return SlotRow(i);
    }
    if (++i == capacity_) i = 0;
  }
  if (size_ + 1 > grow_at_) {
    if (!Rehash(capacity_ + capacity_ / 2)) {
      growth_failed_ = true;
      if (inserted) *inserted = false;
      return nullptr;
    }
    if (inserted) *inserted = true;
    return FindOrInsert(key, nullptr);
  }
  if (inserted) *inserted = true;
  tags_[i] = tag;
  std::memcpy(Slot(i), &key, sizeof key);
  SetMarks(SlotRow(i), 0);
  std::fill_n(SlotRow(i), num_actions_, options_.initial_value);
  ++size_;
  return SlotRow(i);
}

Status QTable::Put(StateKey key, const float* values) {
  float* row = FindOrInsert(key);
  if (row == nullptr) return status();
  std::memcpy(row, values, num_actions_ * sizeof(float));
  return Status::Ok();
}

void QTable::Clear() {
  size_ = 0;
  growth_failed_ = false;
  ++generation_;
  std::memset(tags_.get(), 0, capacity_);
}

Status QTable::Reserve(size_t states) {
  const size_t needed = states + states / 7 + 1;
  if (needed > capacity_ && !Rehash(needed)) {
    return ResourceExhaustedError("the Q-table cannot make room for " +
                                  std::to_string(states) + " states" + LimitText());
  }
  return Status::Ok();
}

std::string QTable::LimitText() const {
  return " (" + std::to_string(MemoryBytes()) + " bytes in use" +
         (options_.max_bytes == 0 ? std::string()
                                  : ", limit " + std::to_string(options_.max_bytes)) +
         ")";
}

Status QTable::status() const {
  if (!growth_failed_) return Status::Ok();
  return ResourceExhaustedError("the Q-table cannot grow past " + std::to_string(size_) +
                                " states" + LimitText());
}

bool QTable::Rehash(size_t new_capacity) {
  const size_t capacity = std::max(new_capacity, kMinCapacity);
  const size_t slot_bytes = stride_ * sizeof(float) + 1;
  if (capacity > SIZE_MAX / slot_bytes) return false;
  if (capacity > kMinCapacity && options_.max_bytes != 0 &&
      capacity * slot_bytes > options_.max_bytes) {
    return false;
  }
  std::unique_ptr<uint8_t[]> tags(new (std::nothrow) uint8_t[capacity]());
  if (tags == nullptr) return false;
  std::unique_ptr<float[], FreeSlots> data(AllocateSlots(capacity * stride_));
  if (data == nullptr) return false;
  std::unique_ptr<uint8_t[]> old_tags = std::exchange(tags_, std::move(tags));
  std::unique_ptr<float[], FreeSlots> old_data = std::exchange(data_, std::move(data));
  const size_t old_capacity = capacity_;
  capacity_ = capacity;
  grow_at_ = GrowAt(capacity_);
  ++generation_;
  for (size_t j = 0; j < old_capacity; ++j) {
    if (old_tags[j] == 0) continue;
    const float* src = old_data.get() + j * stride_;
    StateKey key;
    std::memcpy(&key, src, sizeof key);
    const uint64_t h = Hash(key);
    size_t i = Home(h);
    while (tags_[i] != 0) {
      if (++i == capacity_) i = 0;
    }
    tags_[i] = Tag(h);
    std::memcpy(Slot(i), src, stride_ * sizeof(float));
  }
  return true;
}

float* QTable::AllocateSlots(size_t floats) {
  constexpr size_t kHugePage = size_t{2} << 20;
  const size_t bytes = std::max<size_t>(floats * sizeof(float), 64);
  const size_t align = bytes >= 2 * kHugePage ? kHugePage : 64;
  const size_t rounded = (bytes + align - 1) / align * align;
  void* p = std::aligned_alloc(align, rounded);
  if (p == nullptr) return nullptr;
  // A hint only: where huge pages are unavailable the table works the same.
  if (align == kHugePage) madvise(p, rounded, MADV_HUGEPAGE);
  return static_cast<float*>(p);
}

void QTable::FreeSlots::operator()(float* p) const { std::free(p); }

uint64_t QTable::Fingerprint() const {
  uint64_t sum = Hash(static_cast<uint64_t>(num_actions_)) + size_;
  ForEach([&](StateKey key, const float* row) {
    uint64_t h = Hash(key ^ 0xA5A5A5A5A5A5A5A5ull);
    for (int a = 0; a < num_actions_; ++a) {
      uint32_t bits;
      std::memcpy(&bits, &row[a], sizeof bits);
      h = Hash(h ^ (bits + (static_cast<uint64_t>(a) << 32)));
    }
    sum += h;
  });
  return sum;
}

bool QTable::Equals(const QTable& other) const {
  if (num_actions_ != other.num_actions_ || size_ != other.size_) return false;
  bool equal = true;
  ForEach([&](StateKey key, const float* row) {
    if (!equal) return;
    const float* theirs = other.Find(key);
    equal =
        theirs != nullptr && std::memcmp(row, theirs, num_actions_ * sizeof(float)) == 0;
  });
  return equal;
}

}  // namespace aibo::learning

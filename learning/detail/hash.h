// Mix64: MurmurHash3's 64-bit finalizer, the one hash mix of the learning core
// (Q-table slots, hashed state keys, reward-model buckets, the dreamer's key
// index). Every bit of the input affects every bit of the output. Stored keys
// and table layouts depend on it: changing it changes hashed state keys (and so
// logs written before) and the order a table is walked in.
#ifndef AIBO_LEARNING_DETAIL_HASH_H_
#define AIBO_LEARNING_DETAIL_HASH_H_

#include <cstdint>

namespace aibo::learning::detail {

inline uint64_t Mix64(uint64_t h) {
  h ^= h >> 33;
  h *= 0xFF51AFD7ED558CCDull;
  h ^= h >> 33;
  h *= 0xC4CEB9FE1A85EC53ull;
  h ^= h >> 33;
  return h;
}

}  // namespace aibo::learning::detail

#endif  // AIBO_LEARNING_DETAIL_HASH_H_

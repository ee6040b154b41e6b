// A 128-bit unsigned integer for multiply-high range reduction (GCC and Clang).
#ifndef AIBO_LEARNING_DETAIL_UINT128_H_
#define AIBO_LEARNING_DETAIL_UINT128_H_

#include <cstdint>

namespace aibo::learning::detail {
__extension__ typedef unsigned __int128 uint128;

// floor(x * n / 2^64): maps a 64-bit hash uniformly onto [0, n).
inline uint64_t MulHigh(uint64_t x, uint64_t n) {
  return static_cast<uint64_t>((static_cast<uint128>(x) * n) >> 64);
}
}  // namespace aibo::learning::detail

#endif  // AIBO_LEARNING_DETAIL_UINT128_H_

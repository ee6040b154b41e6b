// What every fuzz target uses to state a property: a broken one prints what
// broke and aborts, which libFuzzer reports as a crash with the input saved.
#ifndef AIBO_FUZZ_FUZZ_CHECK_H_
#define AIBO_FUZZ_FUZZ_CHECK_H_

#include <cstdio>
#include <cstdlib>
#include <string_view>

namespace aibo::fuzz {

inline void Check(bool ok, std::string_view what) {
  if (ok) return;
  std::fprintf(stderr, "fuzz property broken: %.*s\n", static_cast<int>(what.size()),
               what.data());
  std::abort();
}

// The input as text, as the parsers take it.
inline std::string_view AsText(const unsigned char* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

}  // namespace aibo::fuzz

#endif  // AIBO_FUZZ_FUZZ_CHECK_H_

#include "common/quote.h"

#include <cstdio>

namespace aibo {

std::string EscapeForLog(std::string_view bytes) {
  std::string out;
  out.reserve(bytes.size());
  for (const char c : bytes) {
    const auto b = static_cast<unsigned char>(c);
    if (b < 0x20 || b >= 0x7f) {
      char buf[5];
      std::snprintf(buf, sizeof buf, "\\x%02X", b);
      out += buf;
    } else {
      out.push_back(c);
    }
  }
  return out;
}

std::string QuoteForError(std::string_view bytes) {
  if (bytes.size() <= kMaxQuotedBytes) return EscapeForLog(bytes);
  return EscapeForLog(bytes.substr(0, kMaxQuotedBytes)) + "...";
}

}  // namespace aibo

#include "common/quote.h"

#include <gtest/gtest.h>

#include <string>

namespace aibo {
namespace {

TEST(QuoteTest, EscapeForLogMakesControlAndNonAsciiBytesPrintable) {
  EXPECT_EQ(EscapeForLog(std::string("a\x06\r\xff", 4)), "a\\x06\\x0D\\xFF");
}

TEST(QuoteTest, QuoteForErrorKeepsAtMost64BytesOfThePeer) {
  EXPECT_EQ(QuoteForError(std::string(64, 'x')), std::string(64, 'x'));
  EXPECT_EQ(QuoteForError(std::string(65, 'x')), std::string(64, 'x') + "...");
  // Cut before escaping: 64 bytes of the peer, however long their escapes.
  std::string escaped;
  for (int i = 0; i < 64; ++i) escaped += "\\x01";
  EXPECT_EQ(QuoteForError(std::string(100, '\x01')), escaped + "...");
}

}  // namespace
}  // namespace aibo

#include "rcode_bridge/rcode_reader.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <limits>
#include <string>
#include <vector>

namespace aibo::rcode {

// Readable failure messages: kind and escaped text.
void PrintTo(const ReaderEvent& e, std::ostream* os) {
  *os << "{" << static_cast<int>(e.kind) << ", \"" << EscapeForLog(e.text) << "\"";
  if (e.kind == EventKind::kControl) *os << ", " << static_cast<int>(e.control);
  *os << "}";
}

namespace {

using Events = std::vector<ReaderEvent>;

ReaderEvent Line(std::string t) { return {EventKind::kLine, std::move(t)}; }
ReaderEvent Error(std::string t) { return {EventKind::kError, std::move(t)}; }
ReaderEvent Ctl(ControlByte c) { return {EventKind::kControl, {}, c}; }
ReaderEvent Overlong(std::string t) { return {EventKind::kOverlong, std::move(t)}; }
ReaderEvent Binary(std::string t) { return {EventKind::kBinary, std::move(t)}; }
ReaderEvent Truncated(std::string t) { return {EventKind::kTruncated, std::move(t)}; }

Events FeedAll(std::string_view bytes, size_t max = kRobotMaxLineBytes,
               bool close = true) {
  LineReader r(ReaderOptions{max});
  Events out;
  r.Feed(bytes, &out);
  if (close) r.Close(&out);
  return out;
}

// A stream with every feature the reader handles, on a 16-byte limit.
const std::string kStream =
    "AIBO R-CODE\r\n<READY>\r\n\x06"    // banner and ACK
    "GET:Wait\r\n0\r\n"                 // echo and value
    "PLAY:ACT\x16ION:SIT\n"             // SYN inside a line, LF ending
    "cr only\rnext\r\x06\nafter\n"      // CR, and an ACK between CR and LF
    "ERROR: [FOO] is not defined.\r\n"  // longer than 16: overlong wins
    "ERROR: bad\r\n"                    // a short error line
    "bin\001ary\r\n"                    // binary garbage
    "0123456789abcdefXYZ\r\n"           // overlong
    "\x15\r\n"                          // NAK then an empty line
    "part";                             // closed mid-line

const Events kExpected = {
    Line("AIBO R-CODE"),
    Line("<READY>"),
    Ctl(ControlByte::kAck),
    Line("GET:Wait"),
    Line("0"),
    Ctl(ControlByte::kSyn),
    Line("PLAY:ACTION:SIT"),
    Line("cr only"),
    Line("next"),
    Ctl(ControlByte::kAck),
    Line("after"),
    Overlong("ERROR: [FOO] is "),
    Error("ERROR: bad"),
    Binary("bin\x01"
           "ary"),
    Overlong("0123456789abcdef"),
    Ctl(ControlByte::kNak),
    Line(""),
    Truncated("part"),
};

TEST(RcodeReaderTest, WholeStreamGivesExpectedEvents) {
  EXPECT_EQ(FeedAll(kStream, 16), kExpected);
}

TEST(RcodeReaderTest, StreamCutAtEveryPositionGivesSameEvents) {
  for (size_t cut = 0; cut <= kStream.size(); ++cut) {
    LineReader r(ReaderOptions{16});
    Events out;
    r.Feed(std::string_view(kStream).substr(0, cut), &out);
    r.Feed(std::string_view(kStream).substr(cut), &out);
    r.Close(&out);
    EXPECT_EQ(out, kExpected) << "cut at " << cut;
  }
}

TEST(RcodeReaderTest, StreamCutAtEveryPairOfPositionsGivesSameEvents) {
  for (size_t a = 0; a <= kStream.size(); ++a) {
    for (size_t b = a; b <= kStream.size(); b += 7) {
      LineReader r(ReaderOptions{16});
      Events out;
      r.Feed(std::string_view(kStream).substr(0, a), &out);
      r.Feed(std::string_view(kStream).substr(a, b - a), &out);
      r.Feed(std::string_view(kStream).substr(b), &out);
      r.Close(&out);
      ASSERT_EQ(out, kExpected) << "cuts at " << a << ", " << b;
    }
  }
}

TEST(RcodeReaderTest, ByteByByteGivesSameEvents) {
  LineReader r(ReaderOptions{16});
  Events out;
  for (const char c : kStream) r.Feed(std::string_view(&c, 1), &out);
  r.Close(&out);
  EXPECT_EQ(out, kExpected);
}

TEST(RcodeReaderTest, ControlBytesMidLineAreStrippedAndReportedFirst) {
  EXPECT_EQ(FeedAll("GE\x06T:Wa\x15it\x16\r\n"),
            (Events{Ctl(ControlByte::kAck), Ctl(ControlByte::kNak),
                    Ctl(ControlByte::kSyn), Line("GET:Wait")}));
}

TEST(RcodeReaderTest, LoneControlByteIsNotALine) {
  EXPECT_EQ(FeedAll("\x06"), Events{Ctl(ControlByte::kAck)});
}

TEST(RcodeReaderTest, CrLfAndCrLfEndingsEachEndOneLine) {
  EXPECT_EQ(FeedAll("a\rb\nc\r\nd\r\n"),
            (Events{Line("a"), Line("b"), Line("c"), Line("d")}));
}

TEST(RcodeReaderTest, LfCrIsTwoLineEndings) {
  EXPECT_EQ(FeedAll("a\n\rb\n"), (Events{Line("a"), Line(""), Line("b")}));
}

TEST(RcodeReaderTest, CrLfSplitAcrossChunksIsOneEnding) {
  LineReader r;
  Events out;
  r.Feed("x\r", &out);
  r.Feed("\ny\r", &out);
  r.Feed("\n", &out);
  EXPECT_EQ(out, (Events{Line("x"), Line("y")}));
  EXPECT_FALSE(r.HasPartialLine());
}

TEST(RcodeReaderTest, LineAtTheLimitIsKeptOneMoreIsOverlong) {
  EXPECT_EQ(FeedAll("0123456789\r\n", 10), Events{Line("0123456789")});
  EXPECT_EQ(FeedAll("0123456789A\r\nok\r\n", 10),
            (Events{Overlong("0123456789"), Line("ok")}));
}

TEST(RcodeReaderTest, RobotLimitDefaultsTo200Bytes) {
  EXPECT_EQ(FeedAll(std::string(200, 'x') + "\r\n"), Events{Line(std::string(200, 'x'))});
  EXPECT_EQ(FeedAll(std::string(201, 'x') + "\r\n"),
            Events{Overlong(std::string(200, 'x'))});
}

TEST(RcodeReaderTest, VeryLongLineIsReportedOnceAndMemoryStaysBounded) {
  LineReader r(ReaderOptions{8});
  Events out;
  for (int i = 0; i < 10000; ++i) r.Feed("yyyyyyyyyy", &out);
  EXPECT_EQ(out, Events{Overlong("yyyyyyyy")});
  r.Feed("\nok\n", &out);
  EXPECT_EQ(out.back(), Line("ok"));
}

TEST(RcodeReaderTest, OverlongLineCutByCloseIsNotAlsoTruncated) {
  EXPECT_EQ(FeedAll("0123456789ABC", 10), Events{Overlong("0123456789")});
}

TEST(RcodeReaderTest, BinaryGarbageIsAnErrorNotACrash) {
  std::string garbage;
  for (int b = 0; b < 256; ++b) garbage.push_back(static_cast<char>(b));
  LineReader r(ReaderOptions{1000});
  Events out;
  r.Feed(garbage, &out);
  r.Close(&out);
  // NUL..0x05 then 0x07..0x09 up to the LF.
  ASSERT_GE(out.size(), 2u);
  EXPECT_EQ(out[0], Ctl(ControlByte::kAck));
  EXPECT_EQ(out[1].kind, EventKind::kBinary);
  EXPECT_EQ(out[1].text, std::string("\x00\x01\x02\x03\x04\x05\x07\x08\t", 9));
  EXPECT_EQ(out.back().kind, EventKind::kTruncated);
}

TEST(RcodeReaderTest, DeleteIsBinaryTabAndHighBytesAreNot) {
  EXPECT_EQ(FeedAll("a\x7f\n"), Events{Binary("a\x7f")});
  EXPECT_EQ(FeedAll("a\tb \xe9\n"), Events{Line("a\tb \xe9")});
}

TEST(RcodeReaderTest, ErrorLinesAreClassified) {
  const Events out =
      FeedAll("ERROR: [FOO] is not defined.\r\nERRORS: no\r\n ERROR: no\r\n");
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].kind, EventKind::kError);
  EXPECT_EQ(out[0].ErrorMessage(), "[FOO] is not defined.");
  EXPECT_EQ(out[1].kind, EventKind::kLine);
  EXPECT_EQ(out[2].kind, EventKind::kLine);
  EXPECT_EQ(out[2].ErrorMessage(), "");
}

TEST(RcodeReaderTest, CloseMidLineReportsTruncatedThenReaderIsReusable) {
  LineReader r;
  Events out;
  r.Feed("0\r\nGET:Wa", &out);
  EXPECT_TRUE(r.HasPartialLine());
  r.Close(&out);
  EXPECT_EQ(out, (Events{Line("0"), Truncated("GET:Wa")}));
  out.clear();
  r.Feed("\nok\r\n", &out);  // a new stream: the LF is not the tail of an old CR
  r.Close(&out);
  EXPECT_EQ(out, (Events{Line(""), Line("ok")}));
}

TEST(RcodeReaderTest, CloseAfterCompleteLineReportsNothing) {
  EXPECT_EQ(FeedAll("done\r\n"), Events{Line("done")});
  EXPECT_EQ(FeedAll(""), Events{});
}

TEST(RcodeLineBuilderTest, CommandLineEndsInLfAndRespects127Bytes) {
  const auto ok = BuildCommandLine(std::string(126, 'A'));
  ASSERT_TRUE(ok.ok());
  EXPECT_EQ(ok->size(), 127u);
  EXPECT_EQ(ok->back(), '\n');
  const auto too_long = BuildCommandLine(std::string(127, 'A'));
  ASSERT_FALSE(too_long.ok());
  EXPECT_EQ(too_long.status().code(), StatusCode::kOutOfRange);
}

TEST(RcodeLineBuilderTest, LineBreaksAndControlBytesAreRefused) {
  for (const std::string& s :
       std::vector<std::string>{"GET:Wait\r", "GET\n:Wait", "GET:\x06Wait"}) {
    const auto r = BuildCommandLine(s);
    ASSERT_FALSE(r.ok()) << s;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  }
}

TEST(RcodeLineBuilderTest, PlayActionAndPrintLines) {
  const std::vector<std::string> walk = {"0", "200"};
  EXPECT_EQ(BuildPlayActionLine("WALK", walk).value(), "PLAY:ACTION:WALK:0:200\n");
  EXPECT_EQ(BuildPlayActionLine("SIT").value(), "PLAY:ACTION:SIT\n");
  const std::vector<std::string> five = {"Distance", "Pink_Ball", "Pink_Ball_D",
                                         "Pink_Ball_H", "Pink_Ball_V"};
  EXPECT_EQ(BuildPrintLine("%d %d %d %d %d", five).value(),
            "PRINT:\"%d %d %d %d "
            "%d\":Distance:Pink_Ball:Pink_Ball_D:Pink_Ball_H:Pink_Ball_V\n");
  std::vector<std::string> six = five;
  six.push_back("Wait");
  EXPECT_EQ(BuildPrintLine("%d", six).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(BuildPrintLine("say \"hi\"", {}).status().code(),
            StatusCode::kInvalidArgument);
  const std::vector<std::string> long_names(5, std::string(30, 'V'));
  EXPECT_EQ(BuildPrintLine("%d", long_names).status().code(), StatusCode::kOutOfRange);
}

TEST(RcodeLineBuilderTest, ParseGetValue) {
  EXPECT_EQ(ParseGetValue("312").value(), 312);
  EXPECT_EQ(ParseGetValue("<GET> -5").value(), -5);
  EXPECT_FALSE(ParseGetValue("").ok());
  EXPECT_FALSE(ParseGetValue("12ab").ok());
  EXPECT_FALSE(ParseGetValue("ERROR: [X] is not defined.").ok());
}

TEST(RcodeLineBuilderTest, ParsePrintValuesTakesExactlyCountInts) {
  EXPECT_EQ(ParsePrintValues("1 -2\t 30", 3).value(), (std::vector<int>{1, -2, 30}));
  EXPECT_EQ(ParsePrintValues("  7  ", 1).value(), std::vector<int>{7});
  EXPECT_FALSE(ParsePrintValues("1 2", 3).ok());
  EXPECT_FALSE(ParsePrintValues("1 2 3", 2).ok());
  EXPECT_FALSE(ParsePrintValues("", 1).ok());
  EXPECT_FALSE(ParsePrintValues("1 x", 2).ok());
  EXPECT_FALSE(ParsePrintValues("2147483648", 1).ok());  // past an int
  EXPECT_EQ(ParsePrintValues("-2147483648", 1).value(),
            std::vector<int>{std::numeric_limits<int>::min()});
  const Status s = ParsePrintValues("Stopped." + std::string(300, 'x'), 1).status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_LT(s.message().size(), 150u) << s.message();
}

}  // namespace
}  // namespace aibo::rcode

#include "rcode_bridge/sim/rcode_interpreter.h"

#include <gtest/gtest.h>

#include <string>

namespace aibo::sim {
namespace {

class RcodeInterpreterTest : public ::testing::Test {
 protected:
  static WorldOptions Quiet() {
    WorldOptions o;
    o.noise = NoiseOptions{}.Scaled(0.0);
    return o;
  }

  // The reply to a line, without the echo (which is checked).
  std::string Reply(const std::string& line) {
    std::string out;
    EXPECT_TRUE(interpreter_.HandleLine(line, &out));
    const std::string echo = line + "\r\n";
    EXPECT_EQ(out.substr(0, echo.size()), echo);
    return out.substr(std::min(out.size(), echo.size()));
  }

  SimControl control_{Quiet(), SimControlOptions{.speed = 0.0}};
  RcodeInterpreter interpreter_{&control_};
};

TEST_F(RcodeInterpreterTest, BannerEndsWithReadyAndAck) {
  const std::string banner = interpreter_.Connect();
  EXPECT_TRUE(banner.ends_with("\r\n<READY>\r\n\x06")) << banner;
}

TEST_F(RcodeInterpreterTest, ConnectStopsWhatTheRobotWasDoing) {
  EXPECT_EQ(Reply("PLAY:ACTION:SIT"), "");
  interpreter_.Connect();
  EXPECT_EQ(control_.WithWorld([](World& w) { return w.pending_actions(); }), 0);
}

TEST_F(RcodeInterpreterTest, GetReturnsABareValueOrDebugForm) {
  EXPECT_EQ(Reply("GET:Hour"), "14\r\n");
  EXPECT_EQ(Reply("SET:Debug:1"), "");
  EXPECT_EQ(Reply("GET:Hour"), "<GET> 14\r\n");
  EXPECT_EQ(Reply("GET:Nope"), "ERROR: [Nope] is not defined.\r\n");
  EXPECT_EQ(Reply("GET"), "ERROR: GET takes one variable\r\n");
}

TEST_F(RcodeInterpreterTest, TokensSplitOnSpacesAndColonsAndCommentsAreDropped) {
  EXPECT_EQ(Reply("GET Head_Pan"), "0\r\n");
  EXPECT_EQ(Reply("GET:\tHead_Pan  // the pan joint"), "0\r\n");
  EXPECT_EQ(Reply("// nothing but a comment"), "");
  EXPECT_EQ(Reply(" GET:Wait"), "");  // does not start with a letter, digit or ':'
  EXPECT_EQ(Reply(":LABEL"), "");
  EXPECT_EQ(Reply(""), "");
}

TEST_F(RcodeInterpreterTest, PrintFormatsUpToFiveValues) {
  EXPECT_EQ(Reply("PRINT:\"%d|%x|%04d|%-3d|100%%\":255:255:7:1:9"),
            "255|ff|0007|1  |100%\r\n");
  EXPECT_EQ(Reply("PRINT:\"a:b c\""), "a:b c\r\n");
  EXPECT_EQ(Reply("PRINT:\"%d %d %d %d %d %d\":1:2:3:4:5:6"),
            "ERROR: PRINT takes at most five values\r\n");
  EXPECT_EQ(Reply("PRINT:\"%d %d\":1"), "ERROR: PRINT format needs 2 values, got 1\r\n");
  EXPECT_EQ(Reply("PRINT:\"%s\":1"),
            "ERROR: PRINT format supports only %d, %x and %%\r\n");
  EXPECT_EQ(Reply("PRINT:\"%d\":Nope"), "ERROR: [Nope] is not defined.\r\n");
  EXPECT_EQ(Reply("PRINT:%d:1"),
            "ERROR: PRINT takes \"<format>\" and up to five values\r\n");
}

TEST_F(RcodeInterpreterTest, PrintReadsSensors) {
  EXPECT_EQ(Reply("PRINT:\"%d %d %d %d %d\":Head_Pan:Head_Tilt:Wait:Hour:AU_Voice"),
            "0 0 0 14 0\r\n");
}

TEST_F(RcodeInterpreterTest, UserVariables) {
  EXPECT_EQ(Reply("SET:steps:12"), "");
  EXPECT_EQ(Reply("GET:steps"), "12\r\n");
  EXPECT_EQ(Reply("SET:copy:steps"), "");
  EXPECT_EQ(Reply("PRINT:\"%d\":COPY"), "12\r\n");
  EXPECT_EQ(Reply("SET:Distance:5"), "ERROR: [Distance] is read-only.\r\n");
  EXPECT_EQ(Reply("SET:x:Nope"), "ERROR: [Nope] is not defined.\r\n");
  EXPECT_EQ(Reply("SET:1x:2"), "ERROR: [1x] is not a variable name\r\n");
}

TEST_F(RcodeInterpreterTest, AutoResetAndClrSensors) {
  ASSERT_TRUE(control_.Touch(TouchKind::kHeadPat).ok());
  EXPECT_EQ(Reply("GET:Head_Pat"), "1\r\n");
  EXPECT_EQ(Reply("GET:Head_Pat"), "1\r\n");
  EXPECT_EQ(Reply("CLR:SENSORS"), "");
  EXPECT_EQ(Reply("GET:Head_Pat"), "0\r\n");
  EXPECT_EQ(Reply("SET:AutoReset:1"), "");
  EXPECT_EQ(Reply("GET:AutoReset"), "1\r\n");
  ASSERT_TRUE(control_.Touch(TouchKind::kHeadPat).ok());
  EXPECT_EQ(Reply("GET:Head_Pat"), "1\r\n");
  EXPECT_EQ(Reply("GET:Head_Pat"), "0\r\n");
  EXPECT_EQ(Reply("CLR:THINGS"), "ERROR: [THINGS] is not defined.\r\n");
}

TEST_F(RcodeInterpreterTest, PlayQueuesActionsAndWaitCountsThem) {
  EXPECT_EQ(Reply("PLAY:ACTION:WALK:0:200"), "");
  EXPECT_EQ(Reply("PLAY:ACTION:TURN:-30"), "");
  EXPECT_EQ(Reply("PLAY:ACTION:MOVE_HEAD:-45:-20"), "");
  EXPECT_EQ(Reply("PLAY:MWCID:12"), "");
  EXPECT_EQ(control_.WithWorld([](World& w) { return w.pending_actions(); }), 4);
  EXPECT_EQ(Reply("GET:Wait"), "0\r\n");  // max speed: a read finishes them
  const GroundTruth g = *control_.GetGroundTruth();
  EXPECT_EQ(g.last_song_id, 12);
  EXPECT_DOUBLE_EQ(g.head_pan_deg, -45);
  EXPECT_NEAR(g.pose.heading_deg, 60, 1e-6);
}

TEST_F(RcodeInterpreterTest, PlayErrors) {
  EXPECT_EQ(Reply("PLAY:ACTION:FOO"), "ERROR: [FOO] is not defined.\r\n");
  EXPECT_EQ(Reply("PLAY:ACTION:WALK:0"),
            "ERROR: PLAY:ACTION:WALK takes <direction deg>:<distance mm>\r\n");
  EXPECT_EQ(Reply("PLAY:ACTION:WALK:0:far"), "ERROR: [far] is not a number\r\n");
  EXPECT_EQ(Reply("PLAY:ACTION:WALK:0:-5"),
            "ERROR: walk distance must be 0..10000 mm\r\n");
  EXPECT_EQ(Reply("PLAY:ACTION:SIT:1"), "ERROR: PLAY:ACTION:SIT takes no arguments\r\n");
  EXPECT_EQ(Reply("PLAY:ACTION:SEARCH:BLUE_BALL"),
            "ERROR: [BLUE_BALL] is not defined.\r\n");
  EXPECT_EQ(Reply("PLAY:MWCID:x"), "ERROR: PLAY:MWCID takes one id >= 0\r\n");
  EXPECT_EQ(Reply("PLAY:DANCE:1"), "ERROR: [DANCE] is not defined.\r\n");
  EXPECT_EQ(Reply("PLAY"), "ERROR: PLAY needs ACTION:<name> or MWCID:<id>\r\n");
  EXPECT_EQ(Reply("JUMP:HIGH"), "ERROR: [JUMP] is not defined.\r\n");
  EXPECT_EQ(control_.WithWorld([](World& w) { return w.pending_actions(); }), 0);
}

TEST_F(RcodeInterpreterTest, StopAndBreakCommands) {
  EXPECT_EQ(Reply("PLAY:ACTION:SIT"), "");
  EXPECT_EQ(Reply("STOP"), "");
  EXPECT_EQ(control_.WithWorld([](World& w) { return w.pending_actions(); }), 0);
  EXPECT_EQ(Reply("PLAY:ACTION:SIT"), "");
  EXPECT_EQ(Reply("!"), "\x06");
  EXPECT_EQ(control_.WithWorld([](World& w) { return w.pending_actions(); }), 0);
  EXPECT_EQ(Reply("!!"), "\x06");
  EXPECT_EQ(Reply("SET:v:3"), "");
  EXPECT_EQ(Reply("SET:AutoReset:1"), "");
  EXPECT_EQ(Reply("!!!"), "\x06");
  EXPECT_EQ(Reply("GET:v"), "ERROR: [v] is not defined.\r\n");
  EXPECT_EQ(Reply("GET:AutoReset"), "0\r\n");
}

TEST_F(RcodeInterpreterTest, StopWalkIsImmediate) {
  EXPECT_EQ(Reply("PLAY:ACTION:WALK:0:400"), "");
  EXPECT_EQ(Reply("PLAY:ACTION:STOP_WALK"), "");
  EXPECT_EQ(control_.WithWorld([](World& w) { return w.pending_actions(); }), 0);
}

TEST_F(RcodeInterpreterTest, DissClosesAfterTheEcho) {
  std::string out;
  EXPECT_FALSE(interpreter_.HandleLine("@DISS", &out));
  EXPECT_EQ(out, "@DISS\r\n");
}

TEST_F(RcodeInterpreterTest, FramingErrors) {
  std::string out;
  interpreter_.HandleFramingError({rcode::EventKind::kOverlong, "x"}, &out);
  EXPECT_EQ(out, "ERROR: line too long (at most 127 bytes with the newline)\r\n");
  out.clear();
  interpreter_.HandleFramingError({rcode::EventKind::kBinary, "\x01"}, &out);
  EXPECT_EQ(out, "ERROR: line holds control characters\r\n");
}

}  // namespace
}  // namespace aibo::sim

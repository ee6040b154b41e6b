#include "rcode_bridge/sim/rcode_interpreter.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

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

  struct Exchange {
    std::string line;
    std::string reply;
  };
  // Sends each line in turn and expects its reply.
  void ExpectReplies(const std::vector<Exchange>& exchanges) {
    for (const Exchange& e : exchanges) EXPECT_EQ(Reply(e.line), e.reply) << e.line;
  }

  int PendingActions() {
    return control_.WithWorld([](World& w) { return w.pending_actions(); });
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
  EXPECT_EQ(PendingActions(), 0);
}

TEST_F(RcodeInterpreterTest, GetReturnsABareValueOrDebugForm) {
  ExpectReplies({
      {"GET:Hour", "14\r\n"},
      {"SET:Debug:1", ""},
      {"GET:Hour", "<GET> 14\r\n"},
      {"GET:Nope", "ERROR: [Nope] is not defined.\r\n"},
      {"GET", "ERROR: GET takes one variable\r\n"},
  });
}

TEST_F(RcodeInterpreterTest, TokensSplitOnSpacesAndColonsAndCommentsAreDropped) {
  ExpectReplies({
      {"GET Head_Pan", "0\r\n"},
      {"GET:\tHead_Pan  // the pan joint", "0\r\n"},
      {"// nothing but a comment", ""},
      {" GET:Wait", ""},  // does not start with a letter, digit or ':'
      {":LABEL", ""},
      {"", ""},
  });
}

TEST_F(RcodeInterpreterTest, PrintFormatsUpToFiveValues) {
  ExpectReplies({
      {"PRINT:\"%d|%x|%04d|%-3d|100%%\":255:255:7:1:9", "255|ff|0007|1  |100%\r\n"},
      {"PRINT:\"a:b c\"", "a:b c\r\n"},
      {"PRINT:\"%d %d %d %d %d %d\":1:2:3:4:5:6",
       "ERROR: PRINT takes at most five values\r\n"},
      {"PRINT:\"%d %d\":1", "ERROR: PRINT format needs 2 values, got 1\r\n"},
      {"PRINT:\"%s\":1", "ERROR: PRINT format supports only %d, %x and %%\r\n"},
      {"PRINT:\"%d\":Nope", "ERROR: [Nope] is not defined.\r\n"},
      {"PRINT:%d:1", "ERROR: PRINT takes \"<format>\" and up to five values\r\n"},
  });
}

TEST_F(RcodeInterpreterTest, PrintReadsSensors) {
  EXPECT_EQ(Reply("PRINT:\"%d %d %d %d %d\":Head_Pan:Head_Tilt:Wait:Hour:AU_Voice"),
            "0 0 0 14 0\r\n");
}

TEST_F(RcodeInterpreterTest, UserVariables) {
  ExpectReplies({
      {"SET:steps:12", ""},
      {"GET:steps", "12\r\n"},
      {"SET:copy:steps", ""},
      {"PRINT:\"%d\":COPY", "12\r\n"},
      {"SET:Distance:5", "ERROR: [Distance] is read-only.\r\n"},
      {"SET:x:Nope", "ERROR: [Nope] is not defined.\r\n"},
      {"SET:1x:2", "ERROR: [1x] is not a variable name\r\n"},
  });
}

TEST_F(RcodeInterpreterTest, AutoResetAndClrSensors) {
  // Without AutoReset a pat reads 1 until CLR:SENSORS clears it.
  ASSERT_TRUE(control_.Touch(TouchKind::kHeadPat).ok());
  ExpectReplies({
      {"GET:Head_Pat", "1\r\n"},
      {"GET:Head_Pat", "1\r\n"},
      {"CLR:SENSORS", ""},
      {"GET:Head_Pat", "0\r\n"},
      {"SET:AutoReset:1", ""},
      {"GET:AutoReset", "1\r\n"},
  });
  // With it, reading it clears it.
  ASSERT_TRUE(control_.Touch(TouchKind::kHeadPat).ok());
  ExpectReplies({
      {"GET:Head_Pat", "1\r\n"},
      {"GET:Head_Pat", "0\r\n"},
      {"CLR:THINGS", "ERROR: [THINGS] is not defined.\r\n"},
  });
}

TEST_F(RcodeInterpreterTest, PlayQueuesActionsAndWaitCountsThem) {
  ExpectReplies({
      {"PLAY:ACTION:WALK:0:200", ""},
      {"PLAY:ACTION:TURN:-30", ""},
      {"PLAY:ACTION:MOVE_HEAD:-45:-20", ""},
      {"PLAY:MWCID:12", ""},
  });
  EXPECT_EQ(PendingActions(), 4);
  EXPECT_EQ(Reply("GET:Wait"), "0\r\n");  // max speed: a read finishes them
  const GroundTruth g = *control_.GetGroundTruth();
  EXPECT_EQ(g.last_song_id, 12);
  EXPECT_DOUBLE_EQ(g.head_pan_deg, -45);
  EXPECT_NEAR(g.pose.heading_deg, 60, 1e-6);
}

TEST_F(RcodeInterpreterTest, PlayErrors) {
  ExpectReplies({
      {"PLAY:ACTION:FOO", "ERROR: [FOO] is not defined.\r\n"},
      {"PLAY:ACTION:WALK:0",
       "ERROR: PLAY:ACTION:WALK takes <direction deg>:<distance mm>\r\n"},
      {"PLAY:ACTION:WALK:0:far", "ERROR: [far] is not a number\r\n"},
      {"PLAY:ACTION:WALK:0:-5", "ERROR: walk distance -5 mm is outside 0..10000 mm\r\n"},
      {"PLAY:ACTION:SIT:1", "ERROR: PLAY:ACTION:SIT takes no arguments\r\n"},
      {"PLAY:ACTION:SEARCH:BLUE_BALL", "ERROR: [BLUE_BALL] is not defined.\r\n"},
      {"PLAY:MWCID:x", "ERROR: PLAY:MWCID takes one id >= 0\r\n"},
      {"PLAY:DANCE:1", "ERROR: [DANCE] is not defined.\r\n"},
      {"PLAY", "ERROR: PLAY needs ACTION:<name> or MWCID:<id>\r\n"},
      {"JUMP:HIGH", "ERROR: [JUMP] is not defined.\r\n"},
  });
  EXPECT_EQ(PendingActions(), 0);
}

TEST_F(RcodeInterpreterTest, NumbersOutsideTheirRangeAreErrorsNamingThem) {
  const std::string int32 = " is out of range (-2147483648..2147483647)\r\n";
  ExpectReplies({
      {"PLAY:ACTION:TURN:9000000000000000000", "ERROR: [9000000000000000000]" + int32},
      {"PLAY:ACTION:TURN:-99999999999999999999999",
       "ERROR: [-99999999999999999999999]" + int32},
      {"PLAY:ACTION:TURN:3601",
       "ERROR: turn angle 3601 deg is outside -3600..3600 deg\r\n"},
      {"PLAY:MWCID:4294967296", "ERROR: [4294967296]" + int32},
      {"PLAY:MWCID:-1", "ERROR: PLAY:MWCID takes one id >= 0\r\n"},
      {"SET:x:2147483648", "ERROR: [2147483648]" + int32},
      {"PRINT:\"%d\":-2147483649", "ERROR: [-2147483649]" + int32},
      {"GET:Wait", "0\r\n"},
      {"PLAY:ACTION:TURN:-3600", ""},
      {"PLAY:MWCID:2147483647", ""},
      {"GET:Wait", "0\r\n"},  // max speed: a read finishes them
      {"SET:x:-2147483648", ""},
      {"GET:x", "-2147483648\r\n"},
  });
  EXPECT_EQ(control_.GetGroundTruth()->last_song_id, 2147483647);
}

TEST(RcodeInterpreterCapsTest, FullVariableTableAndActionQueueAreErrorsNamingThem) {
  WorldOptions wo;
  wo.max_queued_actions = 2;
  SimControl control(wo, SimControlOptions{.speed = 0.0});
  InterpreterOptions io;
  io.max_user_variables = 2;
  RcodeInterpreter interpreter(&control, io);
  auto reply = [&](const std::string& line) {
    std::string out;
    interpreter.HandleLine(line, &out);
    return out.substr(std::min(out.size(), line.size() + 2));  // past the echo
  };
  EXPECT_EQ(reply("SET:a:1"), "");
  EXPECT_EQ(reply("SET:b:2"), "");
  EXPECT_EQ(reply("SET:c:3"),
            "ERROR: variable table is full (2 variables); [c] is not set\r\n");
  EXPECT_EQ(reply("SET:A:4"), "");      // an existing one may change
  EXPECT_EQ(reply("SET:Debug:0"), "");  // the robot's own are not counted
  EXPECT_EQ(reply("GET:a"), "4\r\n");
  EXPECT_EQ(reply("GET:c"), "ERROR: [c] is not defined.\r\n");
  EXPECT_EQ(reply("!!!"), "\x06");  // stop and reset frees the table
  EXPECT_EQ(reply("SET:c:3"), "");

  EXPECT_EQ(reply("PLAY:ACTION:SIT"), "");  // running
  EXPECT_EQ(reply("PLAY:ACTION:STAND"), "");
  EXPECT_EQ(reply("PLAY:ACTION:LIE"), "");
  EXPECT_EQ(reply("PLAY:ACTION:SIT"), "ERROR: action queue is full (2 actions)\r\n");
  EXPECT_EQ(control.WithWorld([](World& w) { return w.pending_actions(); }), 3);
  EXPECT_EQ(reply("GET:Wait"), "0\r\n");  // max speed: a read finishes them
  EXPECT_EQ(reply("PLAY:ACTION:SIT"), "");
}

TEST_F(RcodeInterpreterTest, StopAndBreakCommands) {
  ExpectReplies({{"PLAY:ACTION:SIT", ""}, {"STOP", ""}});
  EXPECT_EQ(PendingActions(), 0);
  ExpectReplies({{"PLAY:ACTION:SIT", ""}, {"!", "\x06"}});
  EXPECT_EQ(PendingActions(), 0);
  // "!!!" also forgets the user variables and resets AutoReset.
  ExpectReplies({
      {"!!", "\x06"},
      {"SET:v:3", ""},
      {"SET:AutoReset:1", ""},
      {"!!!", "\x06"},
      {"GET:v", "ERROR: [v] is not defined.\r\n"},
      {"GET:AutoReset", "0\r\n"},
  });
}

TEST_F(RcodeInterpreterTest, StopWalkIsImmediate) {
  ExpectReplies({{"PLAY:ACTION:WALK:0:400", ""}, {"PLAY:ACTION:STOP_WALK", ""}});
  EXPECT_EQ(PendingActions(), 0);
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

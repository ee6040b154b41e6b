#include "clients/joy/keyboard_input.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

namespace aibo::joy {
namespace {

using Keys = std::vector<std::string>;

TEST(DecodeKeysTest, PrintableAndNamedKeys) {
  EXPECT_EQ(DecodeKeys("w"), Keys{"w"});
  EXPECT_EQ(DecodeKeys("wa1."), (Keys{"w", "a", "1", "."}));
  EXPECT_EQ(DecodeKeys(" "), Keys{"space"});
  EXPECT_EQ(DecodeKeys("\r"), Keys{"enter"});
  EXPECT_EQ(DecodeKeys("\n"), Keys{"enter"});
  EXPECT_EQ(DecodeKeys("\t"), Keys{"tab"});
  EXPECT_EQ(DecodeKeys("\x7f"), Keys{"backspace"});
  EXPECT_EQ(DecodeKeys("\x08"), Keys{"backspace"});
  EXPECT_EQ(DecodeKeys("\x01"), Keys{"ctrl-a"});
  EXPECT_EQ(DecodeKeys("\x19"), Keys{"ctrl-y"});
  EXPECT_EQ(DecodeKeys(""), Keys{});
}

TEST(DecodeKeysTest, ArrowsAndEscape) {
  EXPECT_EQ(DecodeKeys("\x1b[A\x1b[B\x1b[C\x1b[D"),
            (Keys{"up", "down", "right", "left"}));
  EXPECT_EQ(DecodeKeys("\x1bOA"), Keys{"up"});  // application cursor mode
  EXPECT_EQ(DecodeKeys("\x1b"), Keys{"escape"});
  EXPECT_EQ(DecodeKeys("w\x1b"), (Keys{"w", "escape"}));
  EXPECT_EQ(DecodeKeys("\x1bw"), (Keys{"escape", "w"}));
  // Modified arrows and function keys are dropped whole.
  EXPECT_EQ(DecodeKeys("\x1b[1;5A"), Keys{});
  EXPECT_EQ(DecodeKeys("\x1b[15~p"), Keys{"p"});
  // A sequence cut off at the end of the read is dropped.
  EXPECT_EQ(DecodeKeys("\x1b[1"), Keys{});
  // Bytes outside ASCII (UTF-8) are dropped.
  EXPECT_EQ(DecodeKeys("\xc3\xa9x"), Keys{"x"});
}

TEST(DecodeKeysTest, EveryDecodedKeyIsAKeyName) {
  std::string all;
  for (int c = 1; c < 0x80; ++c) {
    if (c == 0x1b || c == 3 || c == 26) continue;
    all += static_cast<char>(c);
  }
  for (const std::string& k : DecodeKeys(all)) EXPECT_TRUE(IsKeyName(k)) << k;
}

TEST(KeyIntentTest, TheDefaultKeys) {
  const JoyMapping m = DefaultJoyMapping();
  std::optional<Intent> i = KeyIntent(m, "w");
  ASSERT_TRUE(i);
  EXPECT_EQ(IntentName(*i), "walk_forward");
  EXPECT_EQ(i->source, "key w");
  EXPECT_EQ(IntentName(*KeyIntent(m, "up")), "walk_forward");
  EXPECT_EQ(IntentName(*KeyIntent(m, "left")), "turn_left");
  EXPECT_EQ(IntentName(*KeyIntent(m, "1")), "sit_down");
  EXPECT_EQ(IntentName(*KeyIntent(m, "space")), "stop");
  EXPECT_EQ(IntentName(*KeyIntent(m, "p")), "praise");
  EXPECT_EQ(IntentName(*KeyIntent(m, "n")), "scold");
  EXPECT_EQ(IntentName(*KeyIntent(m, "enter")), "episode_done");
  EXPECT_EQ(IntentName(*KeyIntent(m, "escape")), "quit");
  EXPECT_FALSE(KeyIntent(m, "y"));
  // Decoded bytes through the mapping, as the keyboard loop does.
  std::vector<std::string> names;
  for (const std::string& k : DecodeKeys("w\x1b[Dp ")) {
    names.push_back(IntentName(*KeyIntent(m, k)));
  }
  EXPECT_EQ(names, (Keys{"walk_forward", "turn_left", "praise", "stop"}));
}

TEST(KeyIntentTest, HelpShowsEveryKey) {
  const JoyMapping m = DefaultJoyMapping();
  const std::string help = KeyHelp(m);
  for (const auto& [key, intent] : m.keys) {
    EXPECT_NE(help.find(key + " " + IntentName(intent)), std::string::npos) << key;
  }
  EXPECT_NE(help.find("ctrl-c quits"), std::string::npos);
}

TEST(RawTerminalTest, RefusesWhatIsNotATerminal) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  StatusOr<std::unique_ptr<RawTerminal>> t = RawTerminal::Enter(fds[0]);
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(t.status().message().find("--keyboard needs a terminal"), std::string::npos);
  close(fds[0]);
  close(fds[1]);
}

TEST(RawTerminalTest, ReadsKeysUnbufferedAndRestoresTheTerminal) {
  int master = -1, slave = -1;
  ASSERT_EQ(openpty(&master, &slave, nullptr, nullptr, nullptr), 0);
  termios before{};
  ASSERT_EQ(tcgetattr(slave, &before), 0);
  ASSERT_TRUE(before.c_lflag & ICANON);
  {
    StatusOr<std::unique_ptr<RawTerminal>> t = RawTerminal::Enter(slave);
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    termios raw{};
    ASSERT_EQ(tcgetattr(slave, &raw), 0);
    EXPECT_FALSE(raw.c_lflag & ICANON);
    EXPECT_FALSE(raw.c_lflag & ECHO);
    EXPECT_TRUE(raw.c_lflag & ISIG) << "Ctrl-C must still signal";
    StatusOr<std::string> none = (*t)->Read(10);
    ASSERT_TRUE(none.ok());
    EXPECT_EQ(*none, "");
    ASSERT_EQ(write(master, "w\x1b[A", 4), 4);  // no newline: raw mode hands it over
    StatusOr<std::string> got = (*t)->Read(2000);
    ASSERT_TRUE(got.ok()) << got.status().ToString();
    EXPECT_EQ(DecodeKeys(*got), (Keys{"w", "up"}));
  }
  termios after{};
  ASSERT_EQ(tcgetattr(slave, &after), 0);
  EXPECT_EQ(after.c_lflag, before.c_lflag);
  EXPECT_EQ(after.c_iflag, before.c_iflag);
  close(master);
  close(slave);
}

}  // namespace
}  // namespace aibo::joy

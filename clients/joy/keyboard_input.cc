#include "clients/joy/keyboard_input.h"

#include <errno.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cstring>

namespace aibo::joy {

std::vector<std::string> DecodeKeys(std::string_view bytes) {
  std::vector<std::string> keys;
  size_t i = 0;
  while (i < bytes.size()) {
    const unsigned char c = static_cast<unsigned char>(bytes[i]);
    if (c == 0x1b) {
      if (i + 1 == bytes.size()) {
        keys.push_back("escape");
        ++i;
        continue;
      }
      const char intro = bytes[i + 1];
      if (intro != '[' && intro != 'O') {
        keys.push_back("escape");  // ESC then an ordinary key (Alt-key): both
        ++i;
        continue;
      }
      // A CSI/SS3 sequence: parameters, then one final byte in 0x40..0x7e.
      size_t j = i + 2;
      while (j < bytes.size() && (bytes[j] < 0x40 || bytes[j] > 0x7e)) ++j;
      if (j < bytes.size() && j == i + 2) {
        switch (bytes[j]) {
          case 'A':
            keys.push_back("up");
            break;
          case 'B':
            keys.push_back("down");
            break;
          case 'C':
            keys.push_back("right");
            break;
          case 'D':
            keys.push_back("left");
            break;
          default:
            break;
        }
      }
      i = j + 1;
      continue;
    }
    ++i;
    if (c == '\r' || c == '\n') {
      keys.push_back("enter");
    } else if (c == 0x7f || c == 0x08) {
      keys.push_back("backspace");
    } else if (c == '\t') {
      keys.push_back("tab");
    } else if (c == ' ') {
      keys.push_back("space");
    } else if (c >= 1 && c <= 26) {
      keys.push_back(std::string("ctrl-") + static_cast<char>('a' + c - 1));
    } else if (c > ' ' && c < 0x7f) {
      keys.push_back(std::string(1, static_cast<char>(c)));
    }
  }
  return keys;
}

std::optional<Intent> KeyIntent(const JoyMapping& mapping, std::string_view key) {
  for (const auto& [name, intent] : mapping.keys) {
    if (name != key) continue;
    Intent i = intent;
    i.source = "key " + name;
    return i;
  }
  return std::nullopt;
}

std::string KeyHelp(const JoyMapping& mapping) {
  std::string text;
  std::string line;
  int on_line = 0;
  for (const auto& [key, intent] : mapping.keys) {
    std::string cell = key + " " + IntentName(intent);
    cell.resize(std::max<size_t>(cell.size() + 2, 26), ' ');
    line += cell;
    if (++on_line == 3) {
      while (!line.empty() && line.back() == ' ') line.pop_back();
      text += "  " + line + "\n";
      line.clear();
      on_line = 0;
    }
  }
  while (!line.empty() && line.back() == ' ') line.pop_back();
  if (!line.empty()) text += "  " + line + "\n";
  text += "  ctrl-c quits (after one stop)\n";
  return text;
}

struct RawTerminal::Saved {
  termios attrs;
};

StatusOr<std::unique_ptr<RawTerminal>> RawTerminal::Enter(int fd) {
  if (!isatty(fd)) {
    return FailedPreconditionError(
        "--keyboard needs a terminal on standard input (it reads key presses)");
  }
  auto saved = std::make_unique<Saved>();
  if (tcgetattr(fd, &saved->attrs) != 0) {
    return FailedPreconditionError(std::string("cannot read the terminal's settings: ") +
                                   std::strerror(errno));
  }
  termios raw = saved->attrs;
  // Keys one by one without echo; output processing and ISIG stay, so lines
  // print as usual and Ctrl-C reaches the signal handler.
  raw.c_lflag &= ~static_cast<tcflag_t>(ICANON | ECHO | IEXTEN);
  raw.c_iflag &= ~static_cast<tcflag_t>(IXON | ICRNL);
  raw.c_cc[VMIN] = 0;
  raw.c_cc[VTIME] = 0;
  if (tcsetattr(fd, TCSANOW, &raw) != 0) {
    return FailedPreconditionError(std::string("cannot put the terminal in raw mode: ") +
                                   std::strerror(errno));
  }
  return std::unique_ptr<RawTerminal>(new RawTerminal(fd, std::move(saved)));
}

RawTerminal::RawTerminal(int fd, std::unique_ptr<Saved> saved)
    : fd_(fd), saved_(std::move(saved)) {}

RawTerminal::~RawTerminal() { tcsetattr(fd_, TCSANOW, &saved_->attrs); }

StatusOr<std::string> RawTerminal::Read(int timeout_ms) {
  pollfd p{fd_, POLLIN, 0};
  const int n = poll(&p, 1, timeout_ms);
  if (n < 0) {
    if (errno == EINTR) return std::string();
    return UnavailableError(std::string("the terminal: ") + std::strerror(errno));
  }
  if (n == 0) return std::string();
  char buf[64];
  const ssize_t got = read(fd_, buf, sizeof buf);
  if (got > 0) return std::string(buf, static_cast<size_t>(got));
  if (got < 0 && (errno == EINTR || errno == EAGAIN)) return std::string();
  return UnavailableError("the terminal closed");
}

}  // namespace aibo::joy

#include "rcode_bridge/sim/rcode_interpreter.h"

#include <cctype>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <optional>

namespace aibo::sim {

namespace {

constexpr char kAck = static_cast<char>(rcode::ControlByte::kAck);
constexpr size_t kMaxPrintValues = 5;

std::string Upper(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

// R-CODE integers are 32-bit (inferred: the ERS-210 runs R-CODE on a 32-bit
// CPU, and the bridge reads every value as an int).
constexpr long kMinInt = std::numeric_limits<int32_t>::min();
constexpr long kMaxInt = std::numeric_limits<int32_t>::max();

enum class Literal { kNotANumber, kNumber, kOutOfRange };

// Reads a decimal integer literal into *value.
Literal ParseInt(std::string_view s, long* value) {
  const std::string_view digits = s.starts_with('-') ? s.substr(1) : s;
  if (digits.empty() || digits.find_first_not_of("0123456789") != std::string_view::npos)
    return Literal::kNotANumber;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), *value);
  if (ec != std::errc() || *value < kMinInt || *value > kMaxInt)
    return Literal::kOutOfRange;
  return Literal::kNumber;
}

// A name or value the client sent, as the robot's errors quote it: "[FOO]".
std::string Bracketed(std::string_view sent) {
  return "[" + rcode::QuoteForError(sent) + "]";
}

std::string NotDefined(std::string_view name) {
  return Bracketed(name) + " is not defined.";
}

std::string OutOfRange(std::string_view number) {
  return Bracketed(number) + " is out of range (" + std::to_string(kMinInt) + ".." +
         std::to_string(kMaxInt) + ")";
}

// One printf conversion of a PRINT format: "%[-0][width](d|x)".
struct Conversion {
  size_t begin = 0, end = 0;
  std::string spec;
};

// Splits fmt into its conversions; false on anything but %d, %x and %%.
bool ParseFormat(std::string_view fmt, std::vector<Conversion>* out) {
  for (size_t i = 0; i < fmt.size(); ++i) {
    if (fmt[i] != '%') continue;
    Conversion c;
    c.begin = i;
    size_t j = i + 1;
    if (j < fmt.size() && fmt[j] == '%') {
      c.end = j + 1;
      c.spec = "%%";
      out->push_back(c);
      i = j;
      continue;
    }
    while (j < fmt.size() && (fmt[j] == '-' || fmt[j] == '0')) ++j;
    size_t digits = 0;
    while (j < fmt.size() && std::isdigit(static_cast<unsigned char>(fmt[j])) &&
           digits < 3) {
      ++j;
      ++digits;
    }
    if (j >= fmt.size() || (fmt[j] != 'd' && fmt[j] != 'x')) return false;
    c.end = j + 1;
    c.spec = std::string(fmt.substr(i, j - i)) + (fmt[j] == 'd' ? "ld" : "lx");
    out->push_back(c);
    i = j;
  }
  return true;
}

}  // namespace

RcodeInterpreter::RcodeInterpreter(SimControl* control, InterpreterOptions options)
    : control_(control), options_(std::move(options)) {}

std::string RcodeInterpreter::Connect() {
  control_->WithWorld([](World& w) { w.ClearActions(); });
  std::string out;
  for (const std::string& line : options_.banner) WriteLine(line, &out);
  WriteLine("<READY>", &out);
  out.push_back(kAck);
  return out;
}

void RcodeInterpreter::WriteLine(std::string_view line, std::string* out) {
  out->append(line.substr(0, rcode::kRobotMaxLineBytes));
  out->append("\r\n");
}

void RcodeInterpreter::WriteError(std::string_view message, std::string* out) {
  WriteLine("ERROR: " + std::string(message), out);
}

void RcodeInterpreter::HandleFramingError(const rcode::ReaderEvent& event,
                                          std::string* out) {
  if (event.kind == rcode::EventKind::kOverlong) {
    WriteError("line too long (at most " + std::to_string(rcode::kClientMaxLineBytes) +
                   " bytes with the newline)",
               out);
  } else if (event.kind == rcode::EventKind::kBinary) {
    WriteError("line holds control characters", out);
  }
}

bool RcodeInterpreter::HandleLine(std::string_view line, std::string* out) {
  WriteLine(line, out);
  std::string_view trimmed = line;
  while (!trimmed.empty() && (trimmed.back() == ' ' || trimmed.back() == '\t')) {
    trimmed.remove_suffix(1);
  }
  // The break commands: ! emergency, !! normal, !!! stop and reset.
  if (trimmed == "!" || trimmed == "!!" || trimmed == "!!!") {
    control_->WithWorld([&](World& w) {
      w.ClearActions();
      if (trimmed == "!!!") {
        w.ClearSensors();
        w.set_auto_reset(false);
      }
    });
    if (trimmed == "!!!") {
      debug_ = false;
      user_vars_.clear();
    }
    out->push_back(kAck);
    return true;
  }
  if (Upper(trimmed) == "@DISS") return false;
  if (line.empty()) return true;
  const auto first = static_cast<unsigned char>(line.front());
  // Labels (":NAME") belong to stored programs, which the simulator does not run.
  if (!std::isalnum(first)) return true;
  const std::vector<Token> tokens = Tokenize(line);
  if (tokens.empty()) return true;
  Execute(tokens, out);
  return true;
}

std::vector<RcodeInterpreter::Token> RcodeInterpreter::Tokenize(std::string_view line) {
  std::vector<Token> tokens;
  Token current;
  bool in_token = false;
  auto flush = [&] {
    if (in_token) tokens.push_back(std::move(current));
    current = Token{};
    in_token = false;
  };
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (c == '"') {
      flush();
      const size_t close = line.find('"', i + 1);
      const size_t stop = close == std::string_view::npos ? line.size() : close;
      tokens.push_back(Token{std::string(line.substr(i + 1, stop - i - 1)), true});
      i = stop;
      continue;
    }
    if (c == '/' && i + 1 < line.size() && line[i + 1] == '/') break;  // comment
    if (c == ':' || c == ' ' || c == '\t' || c == '\r' || c == '\n') {
      flush();
      continue;
    }
    current.text.push_back(c);
    in_token = true;
  }
  flush();
  return tokens;
}

void RcodeInterpreter::Execute(const std::vector<Token>& tokens, std::string* out) {
  const std::string command = Upper(tokens[0].text);
  if (command == "PLAY") return Play(tokens, out);
  if (command == "GET") return Get(tokens, out);
  if (command == "PRINT") return Print(tokens, out);
  if (command == "SET") return Set(tokens, out);
  if (command == "CLR") {
    if (tokens.size() == 2 && Upper(tokens[1].text) == "SENSORS") {
      control_->WithWorld([](World& w) { w.ClearSensors(); });
      return;
    }
    return WriteError(NotDefined(tokens.size() > 1 ? tokens[1].text : "CLR"), out);
  }
  if (command == "STOP") {
    control_->WithWorld([](World& w) { w.ClearActions(); });
    return;
  }
  WriteError(NotDefined(tokens[0].text), out);
}

void RcodeInterpreter::Play(const std::vector<Token>& tokens, std::string* out) {
  if (tokens.size() < 3) return WriteError("PLAY needs ACTION:<name> or MWCID:<id>", out);
  const std::string kind = Upper(tokens[1].text);
  const std::string name = Upper(tokens[2].text);
  std::vector<long> args;
  for (size_t i = 3; i < tokens.size(); ++i) {
    long v = 0;
    const Literal parsed = ParseInt(tokens[i].text, &v);
    if (parsed == Literal::kOutOfRange)
      return WriteError(OutOfRange(tokens[i].text), out);
    if (parsed == Literal::kNotANumber) {
      if (kind == "ACTION" && name == "SEARCH" && i == 3) break;  // SEARCH:PINK_BALL
      return WriteError(Bracketed(tokens[i].text) + " is not a number", out);
    }
    args.push_back(v);
  }
  std::optional<Action> action;
  if (kind == "MWCID") {
    long id = -1;
    const Literal parsed =
        tokens.size() == 3 ? ParseInt(tokens[2].text, &id) : Literal::kNotANumber;
    if (parsed == Literal::kOutOfRange)
      return WriteError(OutOfRange(tokens[2].text), out);
    if (parsed == Literal::kNotANumber || id < 0) {
      return WriteError("PLAY:MWCID takes one id >= 0", out);
    }
    action = Action::Song(static_cast<int>(id));
  } else if (kind != "ACTION") {
    return WriteError(NotDefined(tokens[1].text), out);
  } else {
    const size_t extra = tokens.size() - 3;
    auto arity = [&](size_t n, std::string_view usage) {
      if (extra == n && args.size() == n) return true;
      WriteError("PLAY:ACTION:" + name + " takes " + std::string(usage), out);
      return false;
    };
    if (name == "SIT") {
      if (!arity(0, "no arguments")) return;
      action = Action::Sit();
    } else if (name == "STAND") {
      if (!arity(0, "no arguments")) return;
      action = Action::Stand();
    } else if (name == "LIE") {
      if (!arity(0, "no arguments")) return;
      action = Action::Lie();
    } else if (name == "WALK") {
      if (!arity(2, "<direction deg>:<distance mm>")) return;
      action = Action::Walk(static_cast<double>(args[0]), static_cast<double>(args[1]));
    } else if (name == "TURN") {
      if (!arity(1, "<angle deg>")) return;
      action = Action::Turn(static_cast<double>(args[0]));
    } else if (name == "MOVE_HEAD") {
      if (!arity(2, "<pan deg>:<tilt deg>")) return;
      action =
          Action::MoveHead(static_cast<double>(args[0]), static_cast<double>(args[1]));
    } else if (name == "SEARCH") {
      if (tokens.size() != 4)
        return WriteError("PLAY:ACTION:SEARCH takes PINK_BALL", out);
      if (Upper(tokens[3].text) != "PINK_BALL")
        return WriteError(NotDefined(tokens[3].text), out);
      action = Action::SearchPinkBall();
    } else if (name == "STOP_WALK") {
      if (!arity(0, "no arguments")) return;
      control_->WithWorld([](World& w) { w.StopWalk(); });
      return;
    } else {
      return WriteError(NotDefined(tokens[2].text), out);
    }
  }
  const Status s = control_->WithWorld([&](World& w) { return w.Enqueue(*action); });
  if (!s.ok()) WriteError(s.message(), out);
}

Status RcodeInterpreter::Resolve(World& world, std::string_view name, long* value) {
  switch (ParseInt(name, value)) {
    case Literal::kNumber:
      return Status::Ok();
    case Literal::kOutOfRange:
      return OutOfRangeError(OutOfRange(name));
    case Literal::kNotANumber:
      break;
  }
  if (const auto sensor = SensorByName(name)) {
    *value = world.ReadSensor(*sensor);
    return Status::Ok();
  }
  const std::string upper = Upper(name);
  if (upper == "AUTORESET") {
    *value = world.auto_reset() ? 1 : 0;
    return Status::Ok();
  }
  if (upper == "DEBUG") {
    *value = debug_ ? 1 : 0;
    return Status::Ok();
  }
  const auto it = user_vars_.find(upper);
  if (it == user_vars_.end()) return NotFoundError(NotDefined(name));
  *value = it->second;
  return Status::Ok();
}

void RcodeInterpreter::Get(const std::vector<Token>& tokens, std::string* out) {
  if (tokens.size() != 2) return WriteError("GET takes one variable", out);
  const std::string& name = tokens[1].text;
  long value = 0;
  Status resolved;
  auto read = [&](World& w) { resolved = Resolve(w, name, &value); };
  if (SensorByName(name)) {
    control_->WithWorldForRead(read);
  } else {
    control_->WithWorld(read);
  }
  if (!resolved.ok()) return WriteError(resolved.message(), out);
  WriteLine((debug_ ? "<GET> " : "") + std::to_string(value), out);
}

void RcodeInterpreter::Print(const std::vector<Token>& tokens, std::string* out) {
  if (tokens.size() < 2 || !tokens[1].quoted) {
    return WriteError("PRINT takes \"<format>\" and up to five values", out);
  }
  const size_t count = tokens.size() - 2;
  if (count > kMaxPrintValues) return WriteError("PRINT takes at most five values", out);
  const std::string& fmt = tokens[1].text;
  std::vector<Conversion> conversions;
  if (!ParseFormat(fmt, &conversions)) {
    return WriteError("PRINT format supports only %d, %x and %%", out);
  }
  size_t needed = 0;
  for (const Conversion& c : conversions) needed += c.spec != "%%";
  if (needed > count) {
    return WriteError("PRINT format needs " + std::to_string(needed) + " values, got " +
                          std::to_string(count),
                      out);
  }
  bool reads_robot = false;
  for (size_t i = 2; i < tokens.size(); ++i)
    reads_robot |= SensorByName(tokens[i].text).has_value();
  std::vector<long> values(count);
  Status resolved;
  auto read = [&](World& w) {
    for (size_t i = 0; i < count && resolved.ok(); ++i) {
      resolved = Resolve(w, tokens[i + 2].text, &values[i]);
    }
  };
  if (reads_robot) {
    control_->WithWorldForRead(read);
  } else {
    control_->WithWorld(read);
  }
  if (!resolved.ok()) return WriteError(resolved.message(), out);
  std::string line;
  size_t pos = 0, next_value = 0;
  for (const Conversion& c : conversions) {
    line.append(fmt, pos, c.begin - pos);
    pos = c.end;
    if (c.spec == "%%") {
      line.push_back('%');
      continue;
    }
    char buf[64];
    std::snprintf(buf, sizeof buf, c.spec.c_str(), values[next_value++]);
    line += buf;
  }
  line.append(fmt, pos, std::string::npos);
  WriteLine(line, out);
}

void RcodeInterpreter::Set(const std::vector<Token>& tokens, std::string* out) {
  if (tokens.size() != 3) return WriteError("SET takes <variable>:<value>", out);
  const std::string& name = tokens[1].text;
  const std::string upper = Upper(name);
  if (SensorByName(name)) return WriteError(Bracketed(name) + " is read-only.", out);
  if (!std::isalpha(static_cast<unsigned char>(name.front()))) {
    return WriteError(Bracketed(name) + " is not a variable name", out);
  }
  long value = 0;
  Status resolved;
  auto apply = [&](World& w) {
    resolved = Resolve(w, tokens[2].text, &value);
    if (resolved.ok() && upper == "AUTORESET") w.set_auto_reset(value != 0);
  };
  if (SensorByName(tokens[2].text)) {
    control_->WithWorldForRead(apply);
  } else {
    control_->WithWorld(apply);
  }
  if (!resolved.ok()) return WriteError(resolved.message(), out);
  if (upper == "AUTORESET") return;
  if (upper == "DEBUG") {
    debug_ = value != 0;
    return;
  }
  if (!user_vars_.contains(upper) && user_vars_.size() >= options_.max_user_variables) {
    return WriteError("variable table is full (" +
                          std::to_string(options_.max_user_variables) + " variables); " +
                          Bracketed(name) + " is not set",
                      out);
  }
  user_vars_[upper] = value;
}

}  // namespace aibo::sim

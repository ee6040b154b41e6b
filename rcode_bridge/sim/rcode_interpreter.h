// RcodeInterpreter: the robot side of R-CODE, one statement at a time.
//
// Turns each line a client sends into the bytes the robot answers (RCODE.md):
// the echo of the line, then whatever the statement prints (a GET value, a
// PRINT line, an ERROR line, an ACK byte). Statements act on the simulated
// world through a SimControl. Transport-free, so the TCP server and tests share
// it. Variables set with SET, Debug and AutoReset belong to the robot and so
// outlive a connection, as they would on the robot.
//
// Thread-safety: not thread-safe; the server drives it from one strand.
#ifndef AIBO_RCODE_BRIDGE_SIM_RCODE_INTERPRETER_H_
#define AIBO_RCODE_BRIDGE_SIM_RCODE_INTERPRETER_H_

#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "rcode_bridge/rcode_reader.h"
#include "rcode_bridge/sim/sim_control.h"

namespace aibo::sim {

struct InterpreterOptions {
  // Banner lines before "<READY>".
  std::vector<std::string> banner = {"AIBO ERS-210 R-CODE (aibo-sim, simulated)",
                                     "No authentication (NOAUTH)"};
  // User variables SET may create; a SET of a new one past this is an ERROR
  // line (they outlive connections, so a client cannot grow them unbounded).
  size_t max_user_variables = 1000;
};

class RcodeInterpreter {
 public:
  // REQUIRES: control outlives the interpreter.
  explicit RcodeInterpreter(SimControl* control, InterpreterOptions options = {});

  // A client connected: the robot stops what it was doing and greets.
  // Returns the banner lines, "<READY>" and the ACK byte.
  std::string Connect();

  // Handles one received line (without its line ending) and appends the
  // reply bytes to *out. Returns false when the connection is to close
  // (@DISS); the reply is still to be sent first.
  bool HandleLine(std::string_view line, std::string* out);

  // Appends the reply to a line the reader rejected (too long, binary).
  void HandleFramingError(const rcode::ReaderEvent& event, std::string* out);

 private:
  struct Token {
    std::string text;
    bool quoted = false;
  };
  static std::vector<Token> Tokenize(std::string_view line);
  void Execute(const std::vector<Token>& tokens, std::string* out);
  void Play(const std::vector<Token>& tokens, std::string* out);
  void Get(const std::vector<Token>& tokens, std::string* out);
  void Print(const std::vector<Token>& tokens, std::string* out);
  void Set(const std::vector<Token>& tokens, std::string* out);
  // The value of a variable or integer literal read under the world lock.
  // Errors (their messages are the robot's ERROR text): NOT_FOUND for an
  // unknown variable, OUT_OF_RANGE for a literal outside 32 bits.
  Status Resolve(World& world, std::string_view name, long* value);
  static void WriteLine(std::string_view line, std::string* out);
  static void WriteError(std::string_view message, std::string* out);

  SimControl* const control_;
  const InterpreterOptions options_;
  bool debug_ = false;
  std::map<std::string, long> user_vars_;  // keys upper-cased
};

}  // namespace aibo::sim

#endif  // AIBO_RCODE_BRIDGE_SIM_RCODE_INTERPRETER_H_

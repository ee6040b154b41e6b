// ChildProcess: a program this process starts and stops (aibod, aibo-sim,
// rcode-bridge, aibo-dash, rsvg-convert...), for the teacher, the tests and
// the benchmarks. Started with posix_spawn: stdin is /dev/null, the signal mask
// is empty whatever the spawning thread blocks, stdout is inherited, piped (its
// lines read with a deadline), sent where stderr goes or appended to a file,
// and stderr is inherited or appended to a file.
//
// Not thread-safe: one owner. The destructor kills (SIGKILL) and reaps a child
// still running.
#ifndef AIBO_COMMON_CHILD_PROCESS_H_
#define AIBO_COMMON_CHILD_PROCESS_H_

#include <sys/types.h>

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/status.h"

namespace aibo {

struct ChildOptions {
  enum class Stdout { kInherit, kPipe, kWithStderr, kFile };

  std::vector<std::string> args;  // after argv[0], which is the binary
  // The child's whole environment ("NAME=value"); nullopt: this process's.
  std::optional<std::vector<std::string>> environment;
  Stdout stdout_to = Stdout::kInherit;
  // stderr is appended to this file (created 0644 if missing); empty: inherited.
  std::string stderr_path;
  // With Stdout::kFile, stdout is appended to this file, likewise.
  std::string stdout_path;
};

class ChildProcess {
 public:
  // Starts `binary` (a path, or a bare name looked up in $PATH). NOT_FOUND
  // naming it when there is no such executable; INTERNAL when the spawn fails.
  static StatusOr<std::unique_ptr<ChildProcess>> Start(const std::string& binary,
                                                       ChildOptions options = {});
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  // The next stdout line, without its '\n'. DEADLINE_EXCEEDED after `timeout`;
  // UNAVAILABLE when the child closed stdout (it exited) or stdout is not piped.
  StatusOr<std::string> ReadLine(std::chrono::milliseconds timeout);
  // Sends `sig` while the child has not been reaped.
  void Signal(int sig);
  // Blocks until the child exits; its exit code, or -signal when a signal
  // killed it. Once reaped, returns the same value again.
  int Wait();
  // SIGTERM, then SIGKILL once `grace` has passed; returns as Wait does.
  int Stop(std::chrono::milliseconds grace = std::chrono::seconds(5));
  // True while the child has not exited (reaps it when it has).
  bool Running();

  pid_t pid() const { return pid_; }
  // The binary's file name, for messages ("aibod").
  const std::string& name() const { return name_; }

 private:
  ChildProcess() = default;
  // Reaps the child if it has exited (waiting for it when `block`).
  void Reap(bool block);

  pid_t pid_ = -1;
  int out_fd_ = -1;
  bool exited_ = false;
  int exit_code_ = 0;
  std::string buf_;  // stdout read past the last line returned
  std::string name_;
};

}  // namespace aibo

#endif  // AIBO_COMMON_CHILD_PROCESS_H_

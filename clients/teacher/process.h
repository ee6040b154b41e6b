// Process: a child process of the teacher (aibo-sim, aibod, rcode-bridge),
// started with posix_spawn, its stdout optionally piped so its first lines can
// be read, its stderr appended to a log file, and stopped by its pid.
//
// Not thread-safe; one owner. The destructor kills a process still running.
#ifndef AIBO_CLIENTS_TEACHER_PROCESS_H_
#define AIBO_CLIENTS_TEACHER_PROCESS_H_

#include <sys/types.h>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "common/status.h"

namespace aibo::teacher {

class Process {
 public:
  // Starts `binary` with `args`. stderr (and stdout unless piped) goes to
  // `log_path`. NOT_FOUND when the binary does not exist, INTERNAL when the
  // spawn fails.
  static StatusOr<std::unique_ptr<Process>> Start(const std::string& binary,
                                                  const std::vector<std::string>& args,
                                                  bool pipe_stdout,
                                                  const std::string& log_path);
  ~Process();
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;

  // The next stdout line. DEADLINE_EXCEEDED after `timeout`, UNAVAILABLE when
  // the process closed stdout (it exited).
  StatusOr<std::string> ReadLine(std::chrono::milliseconds timeout);
  // SIGTERM, then SIGKILL after `grace`; returns the exit code (-signal when
  // killed by one).
  int Stop(std::chrono::milliseconds grace = std::chrono::seconds(5));
  // True while the process has not exited.
  bool Running();
  pid_t pid() const { return pid_; }
  const std::string& name() const { return name_; }

 private:
  Process() = default;
  int Reap(bool block);

  pid_t pid_ = -1;
  int out_fd_ = -1;
  int exit_code_ = 0;
  bool exited_ = false;
  std::string buf_;
  std::string name_;
};

// Polls `path` until it holds a positive integer (a port file); DEADLINE_EXCEEDED.
StatusOr<int> WaitForPortFile(const std::string& path, std::chrono::milliseconds timeout,
                              Process* owner);

}  // namespace aibo::teacher

#endif  // AIBO_CLIENTS_TEACHER_PROCESS_H_

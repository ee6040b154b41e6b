// The teacher's way of starting the programs a seed runs (aibo-sim, aibod,
// rcode-bridge) with their logs, and of waiting for a port file. Plain
// functions; each call is independent, so any thread may use them.
#ifndef AIBO_CLIENTS_TEACHER_DETAIL_PROCESSES_H_
#define AIBO_CLIENTS_TEACHER_DETAIL_PROCESSES_H_

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "common/child_process.h"
#include "common/status.h"

namespace aibo::teacher::detail {

// Starts `binary` with `args`: its stderr (and stdout unless piped) appended to
// `log_path`. NOT_FOUND when the binary does not exist, INTERNAL when the spawn
// fails.
StatusOr<std::unique_ptr<ChildProcess>> StartChild(const std::string& binary,
                                                   std::vector<std::string> args,
                                                   bool pipe_stdout,
                                                   const std::string& log_path);

// Polls `path` until it holds a positive integer (a port file). UNAVAILABLE
// when `owner` (may be null) exits first, DEADLINE_EXCEEDED after `timeout`.
StatusOr<int> WaitForPortFile(const std::string& path, std::chrono::milliseconds timeout,
                              ChildProcess* owner);

}  // namespace aibo::teacher::detail

#endif  // AIBO_CLIENTS_TEACHER_DETAIL_PROCESSES_H_

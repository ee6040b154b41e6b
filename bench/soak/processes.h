// Starting the soak's real processes and waiting for them: the children's
// logs in the soak's directory, the address aibo-sim prints, and aibod's
// config with another memory length.
#ifndef AIBO_BENCH_SOAK_PROCESSES_H_
#define AIBO_BENCH_SOAK_PROCESSES_H_

#include <memory>
#include <string>
#include <vector>

#include "common/child_process.h"

namespace aibo::soak {

// The address a line "... listening on HOST:PORT" in `path` names, once
// `owner` has written it; "" when it exits first or 20 s pass.
std::string WaitForListening(const std::string& path, ChildProcess* owner);

// Options that run `args` with stdout and stderr in dir/NAME.out and .err.
ChildOptions Logged(const std::string& dir, const std::string& name,
                    std::vector<std::string> args);

// Starts `bin`; null (having said why) when it cannot.
std::unique_ptr<ChildProcess> Start(const std::string& bin, ChildOptions o);

// `config` (deploy/aibod.toml) with its learner's memory_length set to `m` (a
// small state space fills its table early, so later growth is not the
// learning's), written to `path`; false (having said why) when it cannot be.
bool WriteConfig(const std::string& config, const std::string& path, int m);

}  // namespace aibo::soak

#endif  // AIBO_BENCH_SOAK_PROCESSES_H_

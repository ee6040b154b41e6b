// Settings: everything aiboctl's command line can say, in one struct so that
// the CLI tree (cli.h) binds its options to it and the commands read it.
//
// A plain value; each Run() call has its own.
#ifndef AIBO_CLIENTS_AIBOCTL_DETAIL_SETTINGS_H_
#define AIBO_CLIENTS_AIBOCTL_DETAIL_SETTINGS_H_

#include <cstdint>
#include <string>
#include <vector>

#include "clients/common/resolve_connection.h"

namespace aibo::aiboctl::detail {

// The learner's modes, as `mode set` takes them.
inline const std::vector<std::string> kModes = {"idle", "teach", "online", "combined",
                                                "offline"};

struct Settings {
  clients::ConnectionFlags connection;  // --addr, --tls, --context, ...
  double timeout_s = 10;
  std::string output = "text";
  std::string context_name;  // config use-context

  std::string mode;
  std::string state;
  std::string memory;
  std::string key;         // policy/why --state-key: a state by its key
  bool ambiguous = false;  // why --ambiguous
  uint64_t id = 0;
  uint32_t sweeps = 0;                    // 0: aibod's configured pass limit
  double tolerance = -1;                  // < 0: configured
  std::string rbf, fading, model_replay;  // "on" | "off" | "" (configured)
  std::vector<std::string> dream_outcomes, dream_modes;
  int64_t dream_since_us = 0;
  double max_time_s = 0;
  std::string format = "jsonl";
  std::string file;
  bool with_frames = false;
  double for_s = 0;
  uint64_t count = 0;
  std::string service;
  double alpha = 0, gamma = 0, lambda = 0, beta = 0, r_rc = 0;
  int memory_length = 0;
  bool reset_table = false;
  std::string shell = "bash";
};

}  // namespace aibo::aiboctl::detail

#endif  // AIBO_CLIENTS_AIBOCTL_DETAIL_SETTINGS_H_

// Config identity: a canonical text encoding of a LearnerConfig, its parse-back,
// a 64-bit content hash, and a diff that names the first differing field.
//
// The store keeps every configuration it has learnt under, keyed by the hash, so
// it can tell whether a snapshot was taken under the configuration in use and, if
// not, whether the log can be re-derived under the new one. The encoding is one
// `key=value` line per field in a fixed order; doubles are written with 17
// significant digits so parse-back is exact. Quantile discretizers encode as
// their edges (they bin identically). Pure functions; thread-safe.
#ifndef AIBO_STORAGE_CONFIG_CODEC_H_
#define AIBO_STORAGE_CONFIG_CODEC_H_

#include <cstdint>
#include <string>
#include <string_view>

#include "common/status.h"
#include "learning/learner_config.h"

namespace aibo::storage {

// The canonical text; equal configs give equal text.
std::string EncodeConfig(const learning::LearnerConfig& config);

// Parses EncodeConfig's output. INVALID_ARGUMENT names the bad line.
StatusOr<learning::LearnerConfig> ParseConfig(std::string_view text);

// FNV-1a 64 of the canonical text.
uint64_t ConfigHash(const learning::LearnerConfig& config);
uint64_t ConfigTextHash(std::string_view canonical_text);

struct ConfigDiff {
  bool equal = true;
  // True when every difference can be re-derived from the raw log: discretizers,
  // masks, memory length, algorithm parameters, policy, reward options, learner
  // kind. Actions and the sensor list (names and order) cannot.
  bool rederivable = true;
  // The first differing field ("sensor.1.discretizer"), and a sentence naming it
  // and both values. When !rederivable, the first field that blocks re-deriving.
  std::string field;
  std::string message;
};

// Compares two canonical texts (stored first).
ConfigDiff DiffConfigs(std::string_view stored_text, std::string_view new_text);

}  // namespace aibo::storage

#endif  // AIBO_STORAGE_CONFIG_CODEC_H_

// Record payloads: the text a parameter-change or dream record carries, so a
// replay repeats the change exactly and a person reading an export sees it.
//
// The form is "key=value" pairs separated by spaces, numbers printed so they
// read back bit for bit ("%.17g"); lists are comma-separated. Decoding refuses
// an unknown key, a missing key or a malformed value with INVALID_ARGUMENT
// naming it, so a damaged record is reported, never half-applied.
// Pure functions; thread-safe.
#ifndef AIBO_STORAGE_RECORD_PAYLOAD_H_
#define AIBO_STORAGE_RECORD_PAYLOAD_H_

#include <string>
#include <string_view>

#include "common/status.h"
#include "learning/dreamer.h"
#include "learning/learner.h"

namespace aibo::storage {

std::string EncodeLiveParams(const learning::LiveParams& params);
StatusOr<learning::LiveParams> DecodeLiveParams(std::string_view text);

// What decides a dream's result: passes, tolerance, RBF, fading memory, model
// replay and the episode filter. Threads, progress and cancel are not kept
// (the result does not depend on them).
std::string EncodeDreamOptions(const learning::DreamOptions& options);
StatusOr<learning::DreamOptions> DecodeDreamOptions(std::string_view text);

}  // namespace aibo::storage

#endif  // AIBO_STORAGE_RECORD_PAYLOAD_H_

// Output formatting shared by aiboctl's commands: the JSON shapes and text
// lines of reward entries, episodes and actions, and the progress bar.
//
// The JSON shapes are aiboctl's interface to scripts (README.md lists them);
// fields are only ever added. Pure functions; thread-safe.
#ifndef AIBO_CLIENTS_AIBOCTL_DETAIL_OUTPUT_H_
#define AIBO_CLIENTS_AIBOCTL_DETAIL_OUTPUT_H_

#include <cstdint>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <string_view>

#include "aibo/v1/common.pb.h"
#include "aibo/v1/policy.pb.h"

namespace aibo::aiboctl::detail {

// A 64-bit state key or hash as JSON writes it: a string of decimal digits,
// since many JSON readers hold numbers as doubles, which cannot carry them.
std::string Key(uint64_t k);

// "remote_control", "positive_final", "negative_final", else "none".
std::string_view KindName(v1::RewardKind k);
// "success", "failure", "aborted", else "none".
std::string_view OutcomeName(v1::Outcome o);

// {"id":0,"name":"do_nothing"}
nlohmann::json ActionJson(const v1::Action& a);
// The <entry> of README.md: id, kind, state, counts, reward, and the previous
// state and action when it is keyed on a transition.
nlohmann::json EntryJson(const v1::RewardEntry& e);
// {"id":1,"steps":12,"outcome":"success"}
nlohmann::json EpisodeJson(const v1::EpisodeSummary& e);

// One line: id, kind, state (and transition), worth and counts.
void PrintEntryText(std::ostream& o, const v1::RewardEntry& e);

// Redraws "[####......]  40%<detail>" in place on `err` (a terminal line);
// `fraction` is clamped to [0, 1].
void DrawProgress(std::ostream& err, double fraction, const std::string& detail);

}  // namespace aibo::aiboctl::detail

#endif  // AIBO_CLIENTS_AIBOCTL_DETAIL_OUTPUT_H_

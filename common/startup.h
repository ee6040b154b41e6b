// What aibod answers while it starts: every call, before its learner is built
// (a store being recovered), is UNAVAILABLE with a message that begins with
// kAibodStarting and goes on to say how far start-up has come, e.g.
// "aibod is starting: recovering the store (5 of 10 records)". Clients tell a
// starting aibod from an unreachable one by this prefix.
#ifndef AIBO_COMMON_STARTUP_H_
#define AIBO_COMMON_STARTUP_H_

#include <string_view>

namespace aibo {

inline constexpr std::string_view kAibodStarting = "aibod is starting";

}  // namespace aibo

#endif  // AIBO_COMMON_STARTUP_H_

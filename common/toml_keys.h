// The one way a TOML configuration file refuses a key it does not know: a
// misspelt key would otherwise leave its default in force without a word.
// aibod's config, aibo-sim's --config and rcode-bridge's --config use it.
//
// Pure functions over caller-owned tables; thread-safe.
#ifndef AIBO_COMMON_TOML_KEYS_H_
#define AIBO_COMMON_TOML_KEYS_H_

#include <toml++/toml.h>

#include <initializer_list>
#include <span>
#include <string_view>

#include "common/status.h"

namespace aibo {

// OK, or INVALID_ARGUMENT naming the first key of `t` that is not in `known`,
// its line and the keys `t` may hold:
//   "line 3: unknown key 'limits.max_variable' (known in [limits]: ...)".
// `where` is the table's name ("" for the top level). The key is quoted with
// QuoteForError.
Status CheckKnownKeys(const toml::table& t, std::string_view where,
                      std::span<const std::string_view> known);
Status CheckKnownKeys(const toml::table& t, std::string_view where,
                      std::initializer_list<std::string_view> known);

// The table `name` of `root`, or nullptr when absent; INVALID_ARGUMENT when
// it is not a table or holds a key not in `known` (as CheckKnownKeys).
StatusOr<const toml::table*> KnownSection(const toml::table& root, std::string_view name,
                                          std::initializer_list<std::string_view> known);

}  // namespace aibo

#endif  // AIBO_COMMON_TOML_KEYS_H_

// How clients read their environment: through a function, so that tests
// (and aiboctl's in-process Run) can give their own variables.
#ifndef AIBO_CLIENTS_COMMON_ENVIRONMENT_H_
#define AIBO_CLIENTS_COMMON_ENVIRONMENT_H_

#include <cstdlib>
#include <functional>
#include <optional>
#include <string>

namespace aibo::clients {

// A variable's value; nullopt when unset or empty.
using Getenv = std::function<std::optional<std::string>(const std::string&)>;

// The process's environment (std::getenv). Thread-safe while nothing sets
// variables.
inline std::optional<std::string> ProcessEnv(const std::string& name) {
  const char* v = std::getenv(name.c_str());
  if (v == nullptr || *v == '\0') return std::nullopt;
  return std::string(v);
}

}  // namespace aibo::clients

#endif  // AIBO_CLIENTS_COMMON_ENVIRONMENT_H_

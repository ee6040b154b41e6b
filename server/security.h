// Security: bearer tokens with roles, and the rules for which listen addresses
// need TLS.
//
// A token file holds one "<role> <token>" per line (# comments); it must not be
// readable by others. Roles: viewer (Policy reads, Events, status), operator
// (everything a viewer may, plus Teleop, modes, parameters, deletions), robot
// (RobotLink only). Immutable after load; safe to share between threads.
#ifndef AIBO_SERVER_SECURITY_H_
#define AIBO_SERVER_SECURITY_H_

#include <string>
#include <string_view>
#include <unordered_map>

#include "common/status.h"

namespace aibo::server {

enum class Role { kViewer, kOperator, kRobot };
std::string_view RoleName(Role role);

class TokenAuth {
 public:
  // Open access: every call allowed (loopback without a token file).
  TokenAuth() = default;
  // FAILED_PRECONDITION for a world-readable file, INVALID_ARGUMENT naming the
  // line for a malformed one, NOT_FOUND for a missing one.
  static StatusOr<TokenAuth> LoadFile(const std::string& path);
  static StatusOr<TokenAuth> Parse(std::string_view text);

  bool enabled() const { return enabled_; }
  // `authorization` is the metadata value ("Bearer <token>"), empty if absent.
  // UNAUTHENTICATED for a missing or unknown token, PERMISSION_DENIED naming
  // the role needed for a token of another role.
  Status Check(std::string_view authorization, Role needed) const;

 private:
  bool enabled_ = false;
  std::unordered_map<std::string, Role> tokens_;
};

// "127.0.0.1:50051" -> true; "[::1]:1", "localhost:1" too. False for anything
// that may be reachable from another host.
bool IsLoopbackAddress(std::string_view address);

// OK, or FAILED_PRECONDITION saying what is missing, for listening on
// `address` with (or without) TLS and tokens.
Status CheckListenPolicy(std::string_view address, bool tls, bool tokens);

}  // namespace aibo::server

#endif  // AIBO_SERVER_SECURITY_H_

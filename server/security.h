// Security: bearer tokens with roles, and the rules for which listen addresses
// need TLS.
//
// A token file holds one "<role> <token> [export]" per line (# comments); it
// must be readable by its owner only (mode 0600 or 0400). Roles: viewer
// (Policy reads, Events, status), operator (everything a viewer may, plus
// Teleop, modes, parameters, deletions, Export), robot (RobotLink only). The
// grant `export` on a viewer line lets that viewer export the raw log too; a
// viewer without it may not (the log holds every sensor frame). Files of
// "<role> <token>" lines read as before. Immutable after load; safe to share
// between threads.
#ifndef AIBO_SERVER_SECURITY_H_
#define AIBO_SERVER_SECURITY_H_

#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>

#include "common/status.h"

namespace aibo::server {

enum class Role { kViewer, kOperator, kRobot };
std::string_view RoleName(Role role);
// "viewer", "operator" or "robot"; nullopt for anything else.
std::optional<Role> RoleFromName(std::string_view name);

// Where a call came in. The Unix socket is trusted by its file permissions
// (only its owner and group may connect): there a token is optional.
enum class Via { kNetwork, kLocalSocket };

class TokenAuth {
 public:
  // Open access: every call allowed (loopback without a token file).
  TokenAuth() = default;
  // FAILED_PRECONDITION naming the file and its mode when group or others may
  // read or write it, INVALID_ARGUMENT naming the line for a malformed one,
  // NOT_FOUND for a missing one.
  static StatusOr<TokenAuth> LoadFile(const std::string& path);
  static StatusOr<TokenAuth> Parse(std::string_view text);

  bool enabled() const { return enabled_; }
  // The role of a call on the local socket that has no token (default
  // operator; an operator may export).
  void set_local_role(Role role) { local_role_ = role; }
  // `authorization` is the metadata value ("Bearer <token>", the scheme in any
  // case as RFC 6750 allows), empty if absent. UNAUTHENTICATED for a missing
  // (except on the local socket) or unknown token, PERMISSION_DENIED naming
  // the role needed for a caller of another role.
  Status Check(std::string_view authorization, Role needed,
               Via via = Via::kNetwork) const;
  // As Check for exporting the raw log: an operator, or a viewer whose line
  // grants `export`; PERMISSION_DENIED saying so for another viewer.
  Status CheckExport(std::string_view authorization, Via via = Via::kNetwork) const;

 private:
  struct Holder {
    Role role = Role::kViewer;
    bool may_export = false;
  };
  // The holder of the token in `authorization`; UNAUTHENTICATED as Check.
  StatusOr<Holder> Find(std::string_view authorization) const;
  // Find, or the local role for a call on the local socket without a token.
  StatusOr<Holder> Caller(std::string_view authorization, Via via) const;

  bool enabled_ = false;
  Role local_role_ = Role::kOperator;
  std::unordered_map<std::string, Holder> tokens_;
};

// True when `address` ("host:port", "[v6]:port", or a bare host) names this
// host only: an IPv4 address in 127.0.0.0/8, ::1 (also IPv4-mapped
// ::ffff:127.x.y.z), or exactly "localhost". Parsed as an address, not matched
// as a prefix: "127.no-such-host.invalid" is a host name and is not loopback.
bool IsLoopbackAddress(std::string_view address);

// OK, or FAILED_PRECONDITION saying what is missing, for listening on
// `address` with (or without) TLS and tokens.
Status CheckListenPolicy(std::string_view address, bool tls, bool tokens);

}  // namespace aibo::server

#endif  // AIBO_SERVER_SECURITY_H_

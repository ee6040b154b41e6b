#include "server/security.h"

#include <sys/stat.h>

#include <fstream>
#include <sstream>

namespace aibo::server {

std::string_view RoleName(Role role) {
  switch (role) {
    case Role::kViewer:
      return "viewer";
    case Role::kOperator:
      return "operator";
    case Role::kRobot:
      return "robot";
  }
  return "viewer";
}

StatusOr<TokenAuth> TokenAuth::LoadFile(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    return NotFoundError("security.token_file: cannot read '" + path + "'");
  }
  if ((st.st_mode & S_IROTH) != 0) {
    return FailedPreconditionError("security.token_file: '" + path +
                                   "' is world-readable; chmod o-rwx it");
  }
  std::ifstream in(path);
  if (!in) return NotFoundError("security.token_file: cannot open '" + path + "'");
  std::stringstream text;
  text << in.rdbuf();
  return Parse(text.str());
}

StatusOr<TokenAuth> TokenAuth::Parse(std::string_view text) {
  TokenAuth auth;
  auth.enabled_ = true;
  std::istringstream in{std::string(text)};
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream fields(line);
    std::string role, token, extra;
    if (!(fields >> role)) continue;
    const std::string where = "security.token_file line " + std::to_string(number);
    if (!(fields >> token) || (fields >> extra)) {
      return InvalidArgumentError(where + ": expected '<role> <token>'");
    }
    Role r;
    if (role == "viewer") {
      r = Role::kViewer;
    } else if (role == "operator") {
      r = Role::kOperator;
    } else if (role == "robot") {
      r = Role::kRobot;
    } else {
      return InvalidArgumentError(where + ": unknown role '" + role +
                                  "' (viewer, operator or robot)");
    }
    if (token.size() < 16) {
      return InvalidArgumentError(where + ": token shorter than 16 characters");
    }
    auth.tokens_[token] = r;
  }
  if (auth.tokens_.empty()) return InvalidArgumentError("security.token_file: no tokens");
  return auth;
}

Status TokenAuth::Check(std::string_view authorization, Role needed) const {
  if (!enabled_) return Status::Ok();
  constexpr std::string_view kBearer = "Bearer ";
  if (authorization.substr(0, kBearer.size()) != kBearer) {
    return UnauthenticatedError("authorization: missing 'Bearer <token>' metadata");
  }
  const auto it = tokens_.find(std::string(authorization.substr(kBearer.size())));
  if (it == tokens_.end()) return UnauthenticatedError("authorization: unknown token");
  const Role have = it->second;
  const bool ok = have == needed || (have == Role::kOperator && needed == Role::kViewer);
  if (!ok) {
    return PermissionDeniedError("authorization: this call needs the " +
                                 std::string(RoleName(needed)) + " role, the token has " +
                                 std::string(RoleName(have)));
  }
  return Status::Ok();
}

bool IsLoopbackAddress(std::string_view address) {
  std::string_view host = address;
  if (!host.empty() && host.front() == '[') {
    const auto close = host.find(']');
    if (close == std::string_view::npos) return false;
    host = host.substr(1, close - 1);
  } else {
    const auto colon = host.rfind(':');
    if (colon != std::string_view::npos) host = host.substr(0, colon);
  }
  if (host == "localhost" || host == "::1") return true;
  return host.substr(0, 4) == "127.";
}

Status CheckListenPolicy(std::string_view address, bool tls, bool tokens) {
  if (IsLoopbackAddress(address)) return Status::Ok();
  if (tls && tokens) return Status::Ok();
  return FailedPreconditionError(
      "listen: '" + std::string(address) + "' is not a loopback address; it needs " +
      (tls ? "" : "TLS (security.tls_cert, security.tls_key)") +
      (!tls && !tokens ? " and " : "") +
      (tokens ? "" : "a token file (security.token_file)"));
}

}  // namespace aibo::server

#include "server/security.h"

#include <arpa/inet.h>
#include <sys/stat.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "common/quote.h"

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

std::optional<Role> RoleFromName(std::string_view name) {
  for (Role r : {Role::kViewer, Role::kOperator, Role::kRobot}) {
    if (name == RoleName(r)) return r;
  }
  return std::nullopt;
}

StatusOr<TokenAuth> TokenAuth::LoadFile(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    return NotFoundError("security.token_file: cannot read '" + path + "'");
  }
  // A token is a password: anyone who may read the file may act with it.
  if ((st.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    return FailedPreconditionError(
        "security.token_file: '" + path + "' has mode " + mode +
        "; group and others must have no access (chmod 600 it)");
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
    std::string role, token, grant, extra;
    if (!(fields >> role)) continue;
    const std::string where = "security.token_file line " + std::to_string(number);
    if (!(fields >> token) || ((fields >> grant) && (fields >> extra))) {
      return InvalidArgumentError(where + ": expected '<role> <token> [export]'");
    }
    const std::optional<Role> named = RoleFromName(role);
    if (!named.has_value()) {
      return InvalidArgumentError(where + ": unknown role '" + QuoteForError(role) +
                                  "' (viewer, operator or robot)");
    }
    const Role r = *named;
    if (token.size() < 16) {
      return InvalidArgumentError(where + ": token shorter than 16 characters");
    }
    if (!grant.empty() && grant != "export") {
      return InvalidArgumentError(where + ": unknown grant '" + QuoteForError(grant) +
                                  "' (the one grant is export)");
    }
    if (!grant.empty() && r == Role::kRobot) {
      return InvalidArgumentError(where + ": a robot token cannot be granted export");
    }
    auth.tokens_[token] = Holder{r, r == Role::kOperator || !grant.empty()};
  }
  if (auth.tokens_.empty()) return InvalidArgumentError("security.token_file: no tokens");
  return auth;
}

StatusOr<TokenAuth::Holder> TokenAuth::Find(std::string_view authorization) const {
  // RFC 6750: the scheme "Bearer" in any case, then one or more spaces.
  constexpr std::string_view kScheme = "bearer";
  bool scheme =
      authorization.size() > kScheme.size() && authorization[kScheme.size()] == ' ';
  for (size_t i = 0; scheme && i < kScheme.size(); ++i) {
    const char c = authorization[i];
    scheme = (c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c) == kScheme[i];
  }
  if (!scheme) {
    return UnauthenticatedError("authorization: missing 'Bearer <token>' metadata");
  }
  std::string_view token = authorization.substr(kScheme.size());
  while (!token.empty() && token.front() == ' ') token.remove_prefix(1);
  const auto it = tokens_.find(std::string(token));
  if (it == tokens_.end()) return UnauthenticatedError("authorization: unknown token");
  return it->second;
}

StatusOr<TokenAuth::Holder> TokenAuth::Caller(std::string_view authorization,
                                              Via via) const {
  if (via == Via::kLocalSocket && authorization.empty()) {
    return Holder{local_role_, local_role_ == Role::kOperator};
  }
  return Find(authorization);
}

Status TokenAuth::Check(std::string_view authorization, Role needed, Via via) const {
  if (!enabled_) return Status::Ok();
  AIBO_ASSIGN_OR_RETURN(Holder holder, Caller(authorization, via));
  const Role have = holder.role;
  const bool ok = have == needed || (have == Role::kOperator && needed == Role::kViewer);
  if (!ok) {
    const bool local = via == Via::kLocalSocket && authorization.empty();
    return PermissionDeniedError(
        "authorization: this call needs the " + std::string(RoleName(needed)) +
        " role, " +
        (local ? "the local socket gives callers without a token " +
                     std::string(RoleName(have)) + " (local_role)"
               : "the token has " + std::string(RoleName(have))));
  }
  return Status::Ok();
}

Status TokenAuth::CheckExport(std::string_view authorization, Via via) const {
  AIBO_RETURN_IF_ERROR(Check(authorization, Role::kViewer, via));
  if (!enabled_) return Status::Ok();
  AIBO_ASSIGN_OR_RETURN(Holder holder, Caller(authorization, via));
  if (holder.may_export) return Status::Ok();
  return PermissionDeniedError(
      "authorization: exporting the raw log needs an operator token or a viewer "
      "token granted export in the token file ('viewer <token> export')");
}

bool IsLoopbackAddress(std::string_view address) {
  std::string_view host = address;
  if (!host.empty() && host.front() == '[') {
    const auto close = host.find(']');
    if (close == std::string_view::npos) return false;
    const std::string_view rest = host.substr(close + 1);
    if (!rest.empty() && rest.front() != ':') return false;
    host = host.substr(1, close - 1);
  } else if (host.find(':') == host.rfind(':')) {
    // One colon at most: "host:port" or a bare host; more is a bare IPv6 address.
    host = host.substr(0, host.find(':'));
  }
  if (host == "localhost") return true;
  const std::string text(host);
  in_addr v4{};
  if (::inet_pton(AF_INET, text.c_str(), &v4) == 1) {
    return (ntohl(v4.s_addr) >> 24) == 127;
  }
  in6_addr v6{};
  if (::inet_pton(AF_INET6, text.c_str(), &v6) == 1) {
    if (IN6_IS_ADDR_LOOPBACK(&v6)) return true;
    return IN6_IS_ADDR_V4MAPPED(&v6) && v6.s6_addr[12] == 127;
  }
  return false;
}

Status CheckListenPolicy(std::string_view address, bool tls, bool tokens) {
  if (IsLoopbackAddress(address)) return Status::Ok();
  if (tls && tokens) return Status::Ok();
  return FailedPreconditionError(
      "listen: '" + QuoteForError(address) + "' is not a loopback address; it needs " +
      (tls ? "" : "TLS (security.tls_cert, security.tls_key)") +
      (!tls && !tokens ? " and " : "") +
      (tokens ? "" : "a token file (security.token_file)"));
}

}  // namespace aibo::server

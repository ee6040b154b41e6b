#include "clients/common/resolve_connection.h"

#include <sys/stat.h>

#include <optional>

#include "clients/common/address.h"
#include "clients/common/clients_config.h"
#include "common/quote.h"

namespace aibo::clients {
namespace {

bool IsSocket(const std::string& path) {
  struct stat st {};
  return stat(path.c_str(), &st) == 0 && S_ISSOCK(st.st_mode);
}

// The first of `given` (flag), env `name`, `from_context` that has a value.
std::string Pick(const std::string& given, const Getenv& getenv, const char* name,
                 const std::optional<std::string>& from_context) {
  if (!given.empty()) return given;
  if (auto v = getenv(name)) return *v;
  return from_context.value_or("");
}

StatusOr<std::optional<bool>> EnvBool(const Getenv& getenv, const char* name) {
  const std::optional<std::string> v = getenv(name);
  if (!v) return std::optional<bool>();
  if (*v == "1" || *v == "true" || *v == "yes" || *v == "on") return std::optional(true);
  if (*v == "0" || *v == "false" || *v == "no" || *v == "off") {
    return std::optional(false);
  }
  return InvalidArgumentError(std::string(name) + "=" + QuoteForError(*v) +
                              " is not a boolean; use 1 or 0");
}

// No address anywhere: the local socket that exists, then loopback TCP.
void DefaultAddresses(const ResolveOptions& o, ConnectionOptions* c) {
  std::vector<std::string> sockets;
  std::string note;
  if (auto env = o.getenv("AIBO_SOCKET")) {
    const std::string path = UnixSocketPath(*env).empty() ? *env : UnixSocketPath(*env);
    sockets.push_back(path);
  }
  sockets.insert(sockets.end(), o.local_sockets.begin(), o.local_sockets.end());
  std::vector<std::string> absent;
  for (const std::string& path : sockets) {
    if (IsSocket(path)) {
      c->addr = "unix:" + path;
      c->fallback_addrs = {kDefaultTcpAddr};
      c->addr_source =
          "no address given: the local socket, then " + std::string(kDefaultTcpAddr);
      return;
    }
    absent.push_back(path);
  }
  c->addr = kDefaultTcpAddr;
  std::string list;
  for (const std::string& p : absent) list += (list.empty() ? "" : ", ") + p;
  c->addr_source =
      "no address given" + (list.empty() ? std::string() : " and no socket at " + list);
}

}  // namespace

StatusOr<ConnectionOptions> ResolveConnection(const ConnectionFlags& flags,
                                              const ResolveOptions& o) {
  const Getenv& env = o.getenv;
  AIBO_ASSIGN_OR_RETURN(const ClientsConfig config,
                        LoadClientsConfig(ClientsConfigPath(env)));
  ConnectionOptions c;
  ClientsContext ctx;
  std::string name = flags.context;
  const char* name_from = "--context";
  if (name.empty()) {
    name = env("AIBO_CONTEXT").value_or("");
    name_from = "AIBO_CONTEXT";
  }
  if (name.empty()) {
    name = config.current_context;
    name_from = "current_context";
  }
  if (!name.empty()) {
    const auto it = config.contexts.find(name);
    if (it == config.contexts.end()) {
      return InvalidArgumentError(
          std::string(name_from) + " names context " + QuoteForError(name) + ", which " +
          (config.exists ? "the clients' config file '" + config.path + "' does not have"
                         : "does not exist: there is no clients' config file '" +
                               config.path + "'") +
          " (run aiboctl config view)");
    }
    ctx = it->second;
    c.context = name;
  }
  const std::string in_context = "context '" + name + "' in " + config.path;
  if (!flags.addr.empty()) {
    c.addr = flags.addr;
    c.addr_source = "--addr";
  } else if (auto a = env("AIBO_ADDR")) {
    c.addr = *a;
    c.addr_source = "AIBO_ADDR";
  } else if (ctx.addr) {
    c.addr = *ctx.addr;
    c.addr_source = in_context;
  } else {
    DefaultAddresses(o, &c);
  }
  AIBO_ASSIGN_OR_RETURN(const std::optional<bool> env_tls, EnvBool(env, "AIBO_TLS"));
  c.tls = flags.tls || env_tls.value_or(ctx.tls.value_or(false));
  c.ca_file = Pick(flags.ca_file, env, "AIBO_CA_FILE", ctx.ca_file);
  c.cert = Pick(flags.cert, env, "AIBO_CERT", ctx.cert);
  c.key = Pick(flags.key, env, "AIBO_KEY", ctx.key);
  if (!flags.token_file.empty()) {
    c.token_file = flags.token_file;
  } else if (auto f = env("AIBO_TOKEN_FILE")) {
    c.token_file = *f;
  } else if (auto t = env("AIBO_TOKEN")) {
    c.token = *t;
  } else {
    c.token_file = ctx.token_file.value_or("");
  }
  return c;
}

StatusOr<Connection> OpenConnection(const ConnectionFlags& flags,
                                    const ResolveOptions& options) {
  AIBO_ASSIGN_OR_RETURN(ConnectionOptions c, ResolveConnection(flags, options));
  return Connection::Open(std::move(c));
}

}  // namespace aibo::clients

// `aiboctl config view|use-context`: the contexts of clients.toml
// (clients/common/clients_config.h). They need no connection to aibod.
#include <nlohmann/json.hpp>
#include <string>

#include "clients/aiboctl/detail/commands.h"
#include "clients/common/clients_config.h"

namespace aibo::aiboctl::detail {
namespace {

nlohmann::json ContextJson(const clients::ClientsContext& c) {
  nlohmann::json j = nlohmann::json::object();
  const auto put = [&j](const char* key, const std::optional<std::string>& v) {
    if (v) j[key] = *v;
  };
  put("addr", c.addr);
  if (c.tls) j["tls"] = *c.tls;
  put("ca_file", c.ca_file);
  put("cert", c.cert);
  put("key", c.key);
  put("token_file", c.token_file);  // the file's name, never what it holds
  return j;
}

}  // namespace

CommandResult CmdConfigView(const Settings& s, const clients::Getenv& env,
                            std::ostream& out) {
  const std::string path = clients::ClientsConfigPath(env);
  AIBO_ASSIGN_OR_RETURN(const clients::ClientsConfig config,
                        clients::LoadClientsConfig(path));
  nlohmann::json contexts = nlohmann::json::object();
  for (const auto& [name, c] : config.contexts) contexts[name] = ContextJson(c);
  if (s.output == "json") {
    out << nlohmann::json{{"file", config.path},
                          {"exists", config.exists},
                          {"current_context", config.current_context},
                          {"contexts", contexts}}
               .dump()
        << '\n';
    return kExitOk;
  }
  out << "file: " << (path.empty() ? "(none: HOME is not set)" : path)
      << (config.exists || path.empty() ? "" : " (absent)") << '\n';
  out << "current context: "
      << (config.current_context.empty() ? "(none)" : config.current_context) << '\n';
  for (const auto& [name, j] : contexts.items()) {
    out << (name == config.current_context ? "* " : "  ") << name;
    for (const auto& [key, value] : j.items()) {
      out << ' ' << key << '='
          << (value.is_string() ? value.get<std::string>() : value.dump());
    }
    out << '\n';
  }
  return kExitOk;
}

CommandResult CmdConfigUseContext(const Settings& s, const clients::Getenv& env,
                                  std::ostream& out) {
  const std::string path = clients::ClientsConfigPath(env);
  AIBO_RETURN_IF_ERROR(clients::UseClientsContext(path, s.context_name));
  out << "current context: " << s.context_name << " (" << path << ")\n";
  return kExitOk;
}

}  // namespace aibo::aiboctl::detail

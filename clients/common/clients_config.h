// The clients' config file, clients.toml, with named contexts the way kubectl
// and etcdctl users expect:
//
//   current_context = "lab"
//   [contexts.lab]
//   addr = "lab-pc.example.org:50051"
//   tls = true
//   ca_file = "lab-ca.pem"        # relative paths: relative to this file
//   cert = "me.pem"
//   key = "me.key"
//   token_file = "lab.token"
//
// Found at $AIBO_CLIENTS_CONFIG, else $XDG_CONFIG_HOME/aibo-learn/clients.toml,
// else ~/.config/aibo-learn/clients.toml. A missing file is no error (there
// are no contexts then). Pure functions over the file; thread-safe, though
// two processes rewriting it at once may lose one's change.
#ifndef AIBO_CLIENTS_COMMON_CLIENTS_CONFIG_H_
#define AIBO_CLIENTS_COMMON_CLIENTS_CONFIG_H_

#include <map>
#include <optional>
#include <string>
#include <string_view>

#include "clients/common/environment.h"
#include "common/status.h"

namespace aibo::clients {

// One named context; an absent key is nullopt. Paths are made absolute.
struct ClientsContext {
  std::optional<std::string> addr;
  std::optional<bool> tls;
  std::optional<std::string> ca_file, cert, key, token_file;
};

struct ClientsConfig {
  std::string path;
  bool exists = false;
  std::string current_context;  // "" when the file names none
  std::map<std::string, ClientsContext> contexts;
};

// Where the file is (see above); "" when neither the variables nor HOME say.
std::string ClientsConfigPath(const Getenv& getenv);

// INVALID_ARGUMENT naming the file and the key (and its line) for a file that
// does not parse, an unknown key, a value of the wrong type, or a
// current_context that names no context; NOT_FOUND when it exists but cannot
// be read.
StatusOr<ClientsConfig> LoadClientsConfig(const std::string& path);

// Parses `text` as the file at `path` (relative paths resolve against its
// directory); errors as LoadClientsConfig.
StatusOr<ClientsConfig> ParseClientsConfig(std::string_view text,
                                           const std::string& path);

// Makes `name` the current context, keeping the rest of the file as written
// (comments included). A missing file is created, mode 0600, with an empty
// context `name` to fill in. INVALID_ARGUMENT when the file exists and has no
// context `name` (or does not load); INTERNAL when it cannot be written (the
// old file is then left as it was).
Status UseClientsContext(const std::string& path, const std::string& name);

}  // namespace aibo::clients

#endif  // AIBO_CLIENTS_COMMON_CLIENTS_CONFIG_H_

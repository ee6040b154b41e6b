#include "clients/common/connection_flags.h"

namespace aibo::clients {

void AddConnectionFlags(CLI::App* app, ConnectionFlags* flags,
                        const std::string& addr_aliases) {
  constexpr char kGroup[] = "Connection to aibod (docs/CLIENTS.md)";
  app->add_option("--addr" + addr_aliases, flags->addr,
                  "aibod's address: host:port or unix:/path (env AIBO_ADDR; default: "
                  "the local socket, then 127.0.0.1:50051)")
      ->group(kGroup);
  app->add_option("--context", flags->context,
                  "use this context of clients.toml (env AIBO_CONTEXT)")
      ->group(kGroup);
  app->add_flag("--tls", flags->tls,
                "connect with TLS, needed off loopback (env AIBO_TLS=1)")
      ->group(kGroup);
  app->add_option("--ca-file", flags->ca_file,
                  "PEM roots aibod's certificate is checked against; implies --tls "
                  "(env AIBO_CA_FILE; default: the system's)")
      ->group(kGroup);
  app->add_option("--cert", flags->cert,
                  "PEM client certificate for mutual TLS, with --key (env AIBO_CERT)")
      ->group(kGroup);
  app->add_option("--key", flags->key, "PEM key of --cert (env AIBO_KEY)")->group(kGroup);
  app->add_option("--token-file", flags->token_file,
                  "file holding the bearer token (env AIBO_TOKEN_FILE, or the token "
                  "itself in AIBO_TOKEN)")
      ->group(kGroup);
}

}  // namespace aibo::clients

// The connection flags every client of aibod takes, added to its CLI11 app in
// one place so that every program spells them alike: --addr, --context,
// --tls, --ca-file, --cert, --key, --token-file (resolve_connection.h says
// how they combine with the environment and clients.toml).
#ifndef AIBO_CLIENTS_COMMON_CONNECTION_FLAGS_H_
#define AIBO_CLIENTS_COMMON_CONNECTION_FLAGS_H_

#include <CLI/CLI.hpp>
#include <string>

#include "clients/common/resolve_connection.h"

namespace aibo::clients {

// Binds the flags to `flags`, which must outlive the parse. `addr_aliases`
// are further names of --addr kept for old scripts (",--aibod"), or "".
void AddConnectionFlags(CLI::App* app, ConnectionFlags* flags,
                        const std::string& addr_aliases = "");

}  // namespace aibo::clients

#endif  // AIBO_CLIENTS_COMMON_CONNECTION_FLAGS_H_

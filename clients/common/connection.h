// The channel factory every client of aibod uses (aiboctl, aibo-joy,
// aibo-dash, rcode-bridge, aibo-teacher): ConnectionOptions - an address, TLS
// files, a token - become gRPC credentials, channels and the bearer token
// each call carries.
//
// Transports: "unix:/path" or "unix:///path" (a socket on this machine),
// plain TCP to loopback, TLS (roots from ca_file, else the system's) and
// mutual TLS (cert + key). Plain TCP off loopback is refused (address.h).
// Where the options come from (flags, environment, clients.toml) is
// connection_flags.h's job; docs/CLIENTS.md documents it for users.
//
// A Connection is a value, cheap to copy; const methods are thread-safe.
#ifndef AIBO_CLIENTS_COMMON_CONNECTION_H_
#define AIBO_CLIENTS_COMMON_CONNECTION_H_

#include <grpcpp/channel.h>
#include <grpcpp/client_context.h>
#include <grpcpp/security/credentials.h>
#include <grpcpp/support/channel_arguments.h>
#include <grpcpp/support/status.h>

#include <memory>
#include <string>
#include <vector>

#include "common/status.h"

namespace aibo::clients {

// Where aibod listens when nothing says otherwise over TCP.
inline constexpr char kDefaultTcpAddr[] = "127.0.0.1:50051";

struct ConnectionOptions {
  std::string addr;  // required: "unix:/path", "unix:///path" or "host:port"
  // Further addresses to try, in order, when addr cannot be reached (set when
  // no address was given: the local socket, then kDefaultTcpAddr).
  std::vector<std::string> fallback_addrs;
  bool tls = false;  // also on when ca_file, cert or key is given
  std::string ca_file;
  std::string cert, key;   // mutual TLS: both or neither
  std::string token_file;  // read with ReadTokenFile; wins over token
  std::string token;       // the bearer token itself (AIBO_TOKEN)
  // For messages only: the context the options came from ("" for none), and
  // what chose addr ("--addr", "AIBO_ADDR", "context 'lab' in FILE", ...).
  std::string context;
  std::string addr_source;
};

class Connection {
 public:
  // A plain connection to `address` with `token` ("": none), unchecked (for
  // peers that are not aibod, as aibo-sim's SimWorld, and for tests).
  explicit Connection(std::string address = kDefaultTcpAddr, std::string token = "");

  // Checks the addresses (INVALID_ARGUMENT for one that does not parse or
  // needs TLS without it), reads the token file and the TLS files
  // (tls_files.h: NOT_FOUND or INVALID_ARGUMENT naming the file).
  static StatusOr<Connection> Open(ConnectionOptions options);

  // addr then fallback_addrs.
  const std::vector<std::string>& addresses() const { return addresses_; }
  const std::string& address() const { return addresses_.front(); }
  const ConnectionOptions& options() const { return options_; }
  bool tls() const { return tls_; }
  const std::string& token() const { return token_; }
  const std::shared_ptr<grpc::ChannelCredentials>& credentials() const {
    return credentials_;
  }

  // A new channel to `address` (default: address()) with these credentials.
  std::shared_ptr<grpc::Channel> NewChannel(grpc::ChannelArguments args = {}) const {
    return NewChannel(address(), std::move(args));
  }
  std::shared_ptr<grpc::Channel> NewChannel(const std::string& address,
                                            grpc::ChannelArguments args) const;

  // Adds "authorization: Bearer <token>" to `ctx` when there is a token.
  void Authorize(grpc::ClientContext* ctx) const;

  // What the user can do about a failed call beyond what its status says,
  // or "": for UNAVAILABLE, that the server wants a client certificate
  // ("pass --cert/--key") or speaks TLS, that this user may not use a Unix
  // socket tried (and which group to join), and which addresses were tried.
  std::string Advice(const grpc::Status& status) const;

 private:
  ConnectionOptions options_;
  std::vector<std::string> addresses_;
  bool tls_ = false;
  std::string token_;
  std::shared_ptr<grpc::ChannelCredentials> credentials_;
};

}  // namespace aibo::clients

#endif  // AIBO_CLIENTS_COMMON_CONNECTION_H_

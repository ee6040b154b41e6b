#include "clients/common/connection.h"

#include <grp.h>
#include <grpcpp/create_channel.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <utility>

#include "clients/common/address.h"
#include "clients/common/tls_files.h"
#include "clients/common/token_file.h"

namespace aibo::clients {
namespace {

bool Mentions(const std::string& text, const char* word) {
  return text.find(word) != std::string::npos;
}

std::string Joined(const std::vector<std::string>& v, const std::string& sep) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : sep) + x;
  return s;
}

// Why this user cannot connect to the socket `path` when its permissions say
// so, or "". aibod's socket is trusted by its mode and group, so the fix is
// membership of the group, not a flag.
std::string SocketPermissionAdvice(const std::string& path) {
  if (path.empty() || ::access(path.c_str(), R_OK | W_OK) == 0 || errno != EACCES) {
    return "";
  }
  std::string advice = "permission denied on the socket " + path;
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    const group* g = ::getgrgid(st.st_gid);
    const std::string name = g != nullptr ? g->gr_name : std::to_string(st.st_gid);
    advice += " (mode " + std::string(mode) + ", group " + name +
              "): only its owner and group may use it; add this user to group " + name +
              " (usermod -aG " + name + " USER, then log in again)";
  } else {
    advice += ": a directory on its path cannot be entered by this user";
  }
  return advice;
}

}  // namespace

Connection::Connection(std::string address, std::string token)
    : addresses_{std::move(address)},
      token_(std::move(token)),
      credentials_(grpc::InsecureChannelCredentials()) {
  options_.addr = addresses_.front();
}

StatusOr<Connection> Connection::Open(ConnectionOptions options) {
  Connection c;
  c.addresses_.assign(1, options.addr);
  c.addresses_.insert(c.addresses_.end(), options.fallback_addrs.begin(),
                      options.fallback_addrs.end());
  c.tls_ = options.tls || !options.ca_file.empty() || !options.cert.empty() ||
           !options.key.empty();
  for (const std::string& a : c.addresses_) {
    if (c.tls_) {
      AIBO_RETURN_IF_ERROR(ClassifyAddress(a).status());
    } else {
      AIBO_RETURN_IF_ERROR(CheckPlainAllowed(a));
    }
  }
  if (c.tls_) {
    AIBO_ASSIGN_OR_RETURN(
        const grpc::SslCredentialsOptions ssl,
        LoadTlsFiles(
            {.ca_file = options.ca_file, .cert = options.cert, .key = options.key}));
    c.credentials_ = grpc::SslCredentials(ssl);
  }
  if (!options.token_file.empty()) {
    AIBO_ASSIGN_OR_RETURN(c.token_, ReadTokenFile(options.token_file));
  } else {
    c.token_ = options.token;
  }
  c.options_ = std::move(options);
  return c;
}

std::shared_ptr<grpc::Channel> Connection::NewChannel(const std::string& address,
                                                      grpc::ChannelArguments args) const {
  return grpc::CreateCustomChannel(address, credentials_, args);
}

void Connection::Authorize(grpc::ClientContext* ctx) const {
  if (!token_.empty()) ctx->AddMetadata("authorization", "Bearer " + token_);
}

std::string Connection::Advice(const grpc::Status& status) const {
  if (status.error_code() != grpc::StatusCode::UNAVAILABLE) return "";
  std::string advice;
  const std::string& m = status.error_message();
  // With TLS 1.3 a server checks the client's certificate after the client
  // has finished its handshake, so a refusal reaches the client only as the
  // connection closing.
  const bool closed = Mentions(m, "Socket closed") || Mentions(m, "Connection reset") ||
                      Mentions(m, "CERTIFICATE_REQUIRED") ||
                      Mentions(m, "certificate required");
  if (closed && tls_ && options_.cert.empty()) {
    advice =
        "it closed the TLS connection, as aibod does when the server wants a "
        "client certificate: pass --cert/--key (or set AIBO_CERT/AIBO_KEY)";
  } else if (closed && tls_) {
    advice =
        "it closed the TLS connection, as aibod does when its tls_client_ca did not "
        "sign the certificate --cert '" +
        options_.cert + "'";
  } else if (closed) {
    advice = "if aibod there serves TLS, pass --tls (and --ca-file)";
  }
  for (const std::string& a : addresses_) {
    const std::string denied = SocketPermissionAdvice(UnixSocketPath(a));
    if (denied.empty()) continue;
    advice += (advice.empty() ? "" : "; ") + denied;
  }
  if (addresses_.size() > 1) {
    if (!advice.empty()) advice += "; ";
    advice += "no address was given, so " + Joined(addresses_, " then ") +
              " were tried; pass --addr, set AIBO_ADDR or choose a context";
  }
  return advice;
}

}  // namespace aibo::clients

// The PEM files of a client's TLS: the roots it trusts (--ca-file) and its
// own certificate and key for mutual TLS (--cert/--key), read and checked
// before any connection is tried, so that a wrong file is named at start-up
// rather than surfacing as a failed handshake.
//
// Pure function over the files; thread-safe.
#ifndef AIBO_CLIENTS_COMMON_TLS_FILES_H_
#define AIBO_CLIENTS_COMMON_TLS_FILES_H_

#include <grpcpp/security/credentials.h>

#include <string>

#include "common/status.h"

namespace aibo::clients {

struct TlsFiles {
  std::string ca_file;  // empty: the system's roots
  std::string cert;     // client certificate chain; with key, or both empty
  std::string key;
};

// The SSL options for gRPC. Errors name the file and the flag it came from:
// NOT_FOUND when a file cannot be read; INVALID_ARGUMENT when only one of
// cert/key is given (naming the missing one), a file holds no PEM certificate
// or key, or the certificate does not match the key.
StatusOr<grpc::SslCredentialsOptions> LoadTlsFiles(const TlsFiles& files);

}  // namespace aibo::clients

#endif  // AIBO_CLIENTS_COMMON_TLS_FILES_H_

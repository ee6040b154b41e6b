// A certificate and the private key it was made for, as PEM text, checked
// before either is handed to gRPC: a wrong file is then named when the
// program starts instead of surfacing as a failed handshake. aibod's
// security.tls_cert/tls_key and the clients' --cert/--key use it.
//
// Pure function over the texts; thread-safe.
#ifndef AIBO_COMMON_TLS_PAIR_H_
#define AIBO_COMMON_TLS_PAIR_H_

#include <string>

#include "common/status.h"

namespace aibo {

struct TlsPairNames {
  std::string cert;  // how to name the certificate in an error: "--cert 'a.pem'"
  std::string key;   // and the key: "--key 'a.key'"
};

// OK, or INVALID_ARGUMENT naming the file: the certificate text holds no PEM
// certificate, the key text no PEM private key (or an encrypted one), the
// certificate does not match the key, or the certificate has expired or is
// not valid yet (by this machine's clock).
Status CheckTlsPair(const std::string& cert_pem, const std::string& key_pem,
                    const TlsPairNames& names);

}  // namespace aibo

#endif  // AIBO_COMMON_TLS_PAIR_H_

#include "clients/common/tls_files.h"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/x509.h>

#include <fstream>
#include <memory>
#include <sstream>

#include "common/tls_pair.h"

namespace aibo::clients {
namespace {

struct BioFree {
  void operator()(BIO* b) const { BIO_free(b); }
};
struct X509Free {
  void operator()(X509* x) const { X509_free(x); }
};
using Bio = std::unique_ptr<BIO, BioFree>;

StatusOr<std::string> ReadPem(const std::string& path, const std::string& flag) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFoundError("cannot read " + flag + " '" + path + "'");
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

Bio MemoryBio(const std::string& pem) {
  return Bio(BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())));
}

std::unique_ptr<X509, X509Free> FirstCertificate(const std::string& pem) {
  Bio bio = MemoryBio(pem);
  return std::unique_ptr<X509, X509Free>(
      PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr));
}

Status NoPem(const std::string& flag, const std::string& path, const std::string& what) {
  ERR_clear_error();
  return InvalidArgumentError(flag + " '" + path + "' holds no PEM " + what);
}

}  // namespace

StatusOr<grpc::SslCredentialsOptions> LoadTlsFiles(const TlsFiles& files) {
  grpc::SslCredentialsOptions ssl;
  if (!files.ca_file.empty()) {
    AIBO_ASSIGN_OR_RETURN(ssl.pem_root_certs, ReadPem(files.ca_file, "--ca-file"));
    if (!FirstCertificate(ssl.pem_root_certs)) {
      return NoPem("--ca-file", files.ca_file, "certificate");
    }
  }
  if (files.cert.empty() != files.key.empty()) {
    return InvalidArgumentError(
        files.cert.empty() ? "--key '" + files.key +
                                 "' is given without --cert: mutual TLS needs both "
                                 "the client certificate and its key"
                           : "--cert '" + files.cert +
                                 "' is given without --key: mutual TLS needs both "
                                 "the client certificate and its key");
  }
  if (files.cert.empty()) return ssl;
  AIBO_ASSIGN_OR_RETURN(ssl.pem_cert_chain, ReadPem(files.cert, "--cert"));
  AIBO_ASSIGN_OR_RETURN(ssl.pem_private_key, ReadPem(files.key, "--key"));
  AIBO_RETURN_IF_ERROR(
      CheckTlsPair(ssl.pem_cert_chain, ssl.pem_private_key,
                   {"--cert '" + files.cert + "'", "--key '" + files.key + "'"}));
  return ssl;
}

}  // namespace aibo::clients

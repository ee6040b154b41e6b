#include "common/tls_pair.h"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/x509.h>

#include <memory>

namespace aibo {
namespace {

struct BioFree {
  void operator()(BIO* b) const { BIO_free(b); }
};
struct X509Free {
  void operator()(X509* x) const { X509_free(x); }
};
struct KeyFree {
  void operator()(EVP_PKEY* k) const { EVP_PKEY_free(k); }
};

std::unique_ptr<BIO, BioFree> MemoryBio(const std::string& pem) {
  return std::unique_ptr<BIO, BioFree>(
      BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())));
}

Status Refuse(const std::string& message) {
  ERR_clear_error();
  return InvalidArgumentError(message);
}

}  // namespace

Status CheckTlsPair(const std::string& cert_pem, const std::string& key_pem,
                    const TlsPairNames& names) {
  auto cert_bio = MemoryBio(cert_pem);
  const std::unique_ptr<X509, X509Free> cert(
      PEM_read_bio_X509(cert_bio.get(), nullptr, nullptr, nullptr));
  if (!cert) return Refuse(names.cert + " holds no PEM certificate");
  auto key_bio = MemoryBio(key_pem);
  const std::unique_ptr<EVP_PKEY, KeyFree> key(
      PEM_read_bio_PrivateKey(key_bio.get(), nullptr, nullptr, nullptr));
  if (!key) return Refuse(names.key + " holds no PEM private key (or it is encrypted)");
  if (X509_check_private_key(cert.get(), key.get()) != 1) {
    return Refuse("the certificate " + names.cert + " does not match the key " +
                  names.key + "; pass the key the certificate was made for");
  }
  // X509_cmp_current_time: negative when the time is before now, 0 on error.
  if (X509_cmp_current_time(X509_get0_notAfter(cert.get())) <= 0) {
    return Refuse("the certificate " + names.cert +
                  " has expired (or its end date cannot be read); renew it");
  }
  if (X509_cmp_current_time(X509_get0_notBefore(cert.get())) >= 0) {
    return Refuse("the certificate " + names.cert +
                  " is not valid yet; check this machine's clock or the certificate");
  }
  return Status::Ok();
}

}  // namespace aibo

#include "self_signed_cert.h"

#include <gtest/gtest.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

#include <cstdio>
#include <memory>

namespace pm::test {
namespace {

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

}  // namespace

bool write_self_signed_cert(const std::string& cert_path, const std::string& key_path) {
  std::unique_ptr<EVP_PKEY, decltype(&EVP_PKEY_free)> key(EVP_EC_gen("P-256"), EVP_PKEY_free);
  std::unique_ptr<X509, decltype(&X509_free)> cert(X509_new(), X509_free);
  if (!key || !cert) {
    ADD_FAILURE() << "OpenSSL could not make a key";
    return false;
  }
  X509_set_version(cert.get(), 2);  // v3, for the SAN extension
  ASN1_INTEGER_set(X509_get_serialNumber(cert.get()), 1);
  X509_gmtime_adj(X509_getm_notBefore(cert.get()), -60);
  X509_gmtime_adj(X509_getm_notAfter(cert.get()), 24 * 3600);
  X509_set_pubkey(cert.get(), key.get());
  X509_NAME* name = X509_get_subject_name(cert.get());
  X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_ASC,
                             reinterpret_cast<const unsigned char*>("localhost"), -1, -1, 0);
  X509_set_issuer_name(cert.get(), name);
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, cert.get(), cert.get(), nullptr, nullptr, 0);
  X509_EXTENSION* san = X509V3_EXT_conf_nid(nullptr, &ctx, NID_subject_alt_name,
                                            "DNS:localhost,IP:127.0.0.1");
  if (san == nullptr || !X509_add_ext(cert.get(), san, -1)) {
    ADD_FAILURE() << "OpenSSL could not add the SAN";
    X509_EXTENSION_free(san);
    return false;
  }
  X509_EXTENSION_free(san);
  if (!X509_sign(cert.get(), key.get(), EVP_sha256())) {
    ADD_FAILURE() << "OpenSSL could not sign the certificate";
    return false;
  }
  std::unique_ptr<std::FILE, FileCloser> c(std::fopen(cert_path.c_str(), "wb"));
  std::unique_ptr<std::FILE, FileCloser> k(std::fopen(key_path.c_str(), "wb"));
  if (!c || !k || !PEM_write_X509(c.get(), cert.get()) ||
      !PEM_write_PrivateKey(k.get(), key.get(), nullptr, nullptr, 0, nullptr, nullptr)) {
    ADD_FAILURE() << "cannot write " << cert_path << " or " << key_path;
    return false;
  }
  return true;
}

}  // namespace pm::test

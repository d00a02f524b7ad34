#pragma once

#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <stdexcept>

namespace pedonav::server {

// Writes a self-signed P-256 certificate for 127.0.0.1 (subject alternative name IP:127.0.0.1,
// valid for a day) and its private key as PEM files, made with OpenSSL's API so the tests need no
// openssl command. A client that trusts `cert` as its CA verifies the server's name too.
inline void write_self_signed_cert(const std::filesystem::path& cert,
                                   const std::filesystem::path& key) {
  const std::unique_ptr<EVP_PKEY, decltype(&EVP_PKEY_free)> pkey(EVP_EC_gen("P-256"),
                                                                 EVP_PKEY_free);
  const std::unique_ptr<X509, decltype(&X509_free)> x509(X509_new(), X509_free);
  if (!pkey || !x509) throw std::runtime_error("OpenSSL could not make a key");
  X509_set_version(x509.get(), 2);
  ASN1_INTEGER_set(X509_get_serialNumber(x509.get()), 1);
  X509_gmtime_adj(X509_getm_notBefore(x509.get()), -60);
  X509_gmtime_adj(X509_getm_notAfter(x509.get()), 24 * 3600);
  X509_set_pubkey(x509.get(), pkey.get());
  X509_NAME* name = X509_get_subject_name(x509.get());
  X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_ASC,
                             reinterpret_cast<const unsigned char*>("127.0.0.1"), -1, -1, 0);
  X509_set_issuer_name(x509.get(), name);
  X509V3_CTX context;
  X509V3_set_ctx_nodb(&context);
  X509V3_set_ctx(&context, x509.get(), x509.get(), nullptr, nullptr, 0);
  X509_EXTENSION* san =
      X509V3_EXT_conf_nid(nullptr, &context, NID_subject_alt_name, "IP:127.0.0.1");
  if (san == nullptr) throw std::runtime_error("OpenSSL could not make the extension");
  X509_add_ext(x509.get(), san, -1);
  X509_EXTENSION_free(san);
  if (X509_sign(x509.get(), pkey.get(), EVP_sha256()) == 0) {
    throw std::runtime_error("OpenSSL could not sign the certificate");
  }
  const auto write = [](const std::filesystem::path& path, const auto& write_pem) {
    const std::unique_ptr<FILE, decltype(&std::fclose)> file(std::fopen(path.c_str(), "w"),
                                                             std::fclose);
    if (!file || write_pem(file.get()) == 0) {
      throw std::runtime_error("cannot write " + path.string());
    }
  };
  write(cert, [&](FILE* file) { return PEM_write_X509(file, x509.get()); });
  write(key, [&](FILE* file) {
    return PEM_write_PrivateKey(file, pkey.get(), nullptr, nullptr, 0, nullptr, nullptr);
  });
}

}  // namespace pedonav::server

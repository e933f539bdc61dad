#include "server/tls_credentials.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include <grpcpp/security/tls_certificate_provider.h>
#include <grpcpp/security/tls_credentials_options.h>
#include <openssl/bio.h>
#include <openssl/bn.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/x509.h>

#include "absl/strings/str_cat.h"

namespace tryon::server {
namespace {

struct BioFree {
  void operator()(BIO* bio) const { BIO_free(bio); }
};
struct X509Free {
  void operator()(X509* cert) const { X509_free(cert); }
};
struct KeyFree {
  void operator()(EVP_PKEY* key) const { EVP_PKEY_free(key); }
};
using BioPtr = std::unique_ptr<BIO, BioFree>;
using X509Ptr = std::unique_ptr<X509, X509Free>;
using KeyPtr = std::unique_ptr<EVP_PKEY, KeyFree>;

absl::StatusOr<std::string> ReadFile(const std::string& flag, const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    return absl::FailedPreconditionError(absl::StrCat(flag, " ", path, ": no such file"));
  }
  if (std::filesystem::is_directory(path, ec)) {
    return absl::FailedPreconditionError(absl::StrCat(flag, " ", path, ": is a directory"));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return absl::FailedPreconditionError(
        absl::StrCat(flag, " ", path, ": cannot be read (permissions?)"));
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (text.str().empty()) {
    return absl::FailedPreconditionError(absl::StrCat(flag, " ", path, ": the file is empty"));
  }
  return text.str();
}

BioPtr MemoryBio(const std::string& text) {
  return BioPtr(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())));
}

absl::StatusOr<X509Ptr> FirstCertificate(const std::string& flag, const std::string& path) {
  auto text = ReadFile(flag, path);
  if (!text.ok()) return text.status();
  BioPtr bio = MemoryBio(*text);
  X509Ptr cert(PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr));
  if (cert == nullptr) {
    return absl::FailedPreconditionError(absl::StrCat(
        flag, " ", path, ": not a PEM certificate (expected -----BEGIN CERTIFICATE-----)"));
  }
  return cert;
}

std::string Asn1TimeText(const ASN1_TIME* time) {
  BioPtr bio(BIO_new(BIO_s_mem()));
  ASN1_TIME_print(bio.get(), time);
  char* data = nullptr;
  const long size = BIO_get_mem_data(bio.get(), &data);
  return std::string(data, static_cast<size_t>(size));
}

}  // namespace

absl::Status ValidateTlsFiles(const TlsFiles& files) {
  if (!files.enabled()) return absl::OkStatus();
  if (files.cert.empty() || files.key.empty()) {
    return absl::InvalidArgumentError(
        files.cert.empty()
            ? "--tls-key or --tls-client-ca given without --tls-cert: TLS needs both --tls-cert "
              "and --tls-key"
            : "--tls-cert given without --tls-key: TLS needs both --tls-cert and --tls-key");
  }
  if (files.reload_seconds < 1) {
    return absl::InvalidArgumentError("--tls-reload-seconds must be >= 1");
  }
  auto cert = FirstCertificate("--tls-cert", files.cert);
  if (!cert.ok()) return cert.status();
  auto key_text = ReadFile("--tls-key", files.key);
  if (!key_text.ok()) return key_text.status();
  BioPtr key_bio = MemoryBio(*key_text);
  KeyPtr key(PEM_read_bio_PrivateKey(key_bio.get(), nullptr, nullptr, nullptr));
  if (key == nullptr) {
    return absl::FailedPreconditionError(absl::StrCat(
        "--tls-key ", files.key,
        ": not an unencrypted PEM private key (expected -----BEGIN PRIVATE KEY-----)"));
  }
  if (X509_check_private_key(cert->get(), key.get()) != 1) {
    return absl::FailedPreconditionError(absl::StrCat("--tls-key ", files.key,
                                                      " does not belong to the certificate in "
                                                      "--tls-cert ",
                                                      files.cert));
  }
  if (files.mutual()) {
    if (auto ca = FirstCertificate("--tls-client-ca", files.client_ca); !ca.ok()) {
      return ca.status();
    }
  }
  return absl::OkStatus();
}

std::shared_ptr<grpc::ServerCredentials> MakeServerCredentials(const TlsFiles& files) {
  if (!files.enabled()) return grpc::InsecureServerCredentials();
  // The watcher re-reads the files every reload_seconds and hands new handshakes the new pair;
  // connections already open keep the session they negotiated.
  auto provider = std::make_shared<grpc::experimental::FileWatcherCertificateProvider>(
      files.key, files.cert, files.client_ca, static_cast<unsigned>(files.reload_seconds));
  grpc::experimental::TlsServerCredentialsOptions options(provider);
  options.watch_identity_key_cert_pairs();
  if (files.mutual()) {
    options.watch_root_certs();
    options.set_cert_request_type(GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
  } else {
    options.set_cert_request_type(GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
  }
  return grpc::experimental::TlsServerCredentials(options);
}

absl::StatusOr<std::string> DescribeCertificateFile(const std::string& path) {
  auto cert = FirstCertificate("certificate", path);
  if (!cert.ok()) return cert.status();
  char subject[512];
  X509_NAME_oneline(X509_get_subject_name(cert->get()), subject, sizeof subject);
  const ASN1_INTEGER* serial = X509_get0_serialNumber(cert->get());
  BIGNUM* number = ASN1_INTEGER_to_BN(serial, nullptr);
  char* decimal = BN_bn2dec(number);
  std::string text = absl::StrCat("subject ", subject, ", serial ", decimal, ", valid until ",
                                  Asn1TimeText(X509_get0_notAfter(cert->get())));
  OPENSSL_free(decimal);
  BN_free(number);
  return text;
}

bool IsLoopbackListenAddress(const std::string& listen) {
  std::string host = listen.substr(0, listen.rfind(':'));
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0 ||
         listen.rfind("unix:", 0) == 0;
}

}  // namespace tryon::server

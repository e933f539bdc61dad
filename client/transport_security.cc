#include "client/transport_security.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"

namespace tryon::client {
namespace {

void FromEnvironment(const char* name, std::string* value) {
  if (const char* env = std::getenv(name); env != nullptr && *env != '\0') *value = env;
}

absl::Status ReadPem(const char* flag, const std::string& path, std::string* pem) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    return absl::FailedPreconditionError(absl::StrCat(flag, " ", path, ": no such file"));
  }
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  if (!in || std::filesystem::is_directory(path, ec) || !(text << in.rdbuf())) {
    return absl::FailedPreconditionError(absl::StrCat(flag, " ", path, ": cannot be read"));
  }
  *pem = text.str();
  // gRPC would only fail the handshake later, with a vaguer message.
  if (pem->find("-----BEGIN ") == std::string::npos) {
    return absl::FailedPreconditionError(
        absl::StrCat(flag, " ", path, ": not a PEM file (no -----BEGIN line)"));
  }
  return absl::OkStatus();
}

}  // namespace

void ApplyTlsEnvironment(TlsOptions* tls) {
  if (const char* env = std::getenv("TRYON_TLS"); env != nullptr) {
    const std::string value = absl::AsciiStrToLower(env);
    tls->enabled = value == "1" || value == "true" || value == "yes" || value == "on";
  }
  FromEnvironment("TRYON_CA", &tls->ca_file);
  FromEnvironment("TRYON_CERT", &tls->cert_file);
  FromEnvironment("TRYON_KEY", &tls->key_file);
  FromEnvironment("TRYON_SERVER_NAME", &tls->server_name);
}

absl::Status LoadTlsFiles(TlsOptions* tls) {
  if (tls->cert_file.empty() != tls->key_file.empty()) {
    return absl::InvalidArgumentError(tls->cert_file.empty() ? "--key needs --cert as well"
                                                             : "--cert needs --key as well");
  }
  if (!tls->ca_file.empty() || !tls->cert_file.empty() || !tls->server_name.empty()) {
    tls->enabled = true;
  }
  if (!tls->ca_file.empty()) {
    if (absl::Status s = ReadPem("--ca", tls->ca_file, &tls->ca_pem); !s.ok()) return s;
  }
  if (!tls->cert_file.empty()) {
    if (absl::Status s = ReadPem("--cert", tls->cert_file, &tls->cert_pem); !s.ok()) return s;
    if (absl::Status s = ReadPem("--key", tls->key_file, &tls->key_pem); !s.ok()) return s;
  }
  return absl::OkStatus();
}

std::shared_ptr<grpc::ChannelCredentials> MakeChannelCredentials(const TlsOptions& tls) {
  if (!tls.enabled) return grpc::InsecureChannelCredentials();
  grpc::SslCredentialsOptions options;
  options.pem_root_certs = tls.ca_pem;  // "" = gRPC's default roots
  options.pem_private_key = tls.key_pem;
  options.pem_cert_chain = tls.cert_pem;
  return grpc::SslCredentials(options);
}

void ApplyTlsChannelArguments(const TlsOptions& tls, grpc::ChannelArguments* args) {
  if (tls.enabled && !tls.server_name.empty()) args->SetSslTargetNameOverride(tls.server_name);
}

std::string TransportHint(const grpc::Status& status, const TlsOptions& tls) {
  if (status.error_code() != grpc::StatusCode::UNAVAILABLE) return "";
  const std::string& message = status.error_message();
  // Nothing listening is a different problem, with its own hint.
  if (message.find("Connection refused") != std::string::npos) return "";
  if (tls.enabled) {
    if (message.find("certificate") != std::string::npos ||
        message.find("CERTIFICATE") != std::string::npos) {
      return "the TLS handshake failed on a certificate: does --ca hold the CA that signed the "
             "server's certificate, does the certificate name the address (else --server-name "
             "NAME), and does the server want a client certificate (--cert/--key)?";
    }
    return "is the server using TLS? The handshake failed: a plaintext server (drop --tls/--ca), "
           "or one that wants a client certificate (--cert FILE --key FILE)";
  }
  return "is the server using TLS? try --tls / --ca FILE (and --cert/--key for mutual TLS)";
}

}  // namespace tryon::client

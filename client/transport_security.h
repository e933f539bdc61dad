#pragma once
// Client-side transport security, shared by the tryon CLI and health_probe: TLS options from
// flags and the environment, their files read and checked, the channel credentials, and the hint
// printed when a client and a server disagree about TLS.

#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "absl/status/status.h"

namespace tryon::client {

struct TlsOptions {
  bool enabled = false;     // --tls (env TRYON_TLS); --ca, --cert or --key imply it
  std::string ca_file;      // --ca (TRYON_CA): PEM roots to verify the server; "" = system roots
  std::string cert_file;    // --cert (TRYON_CERT): PEM client certificate, for mutual TLS
  std::string key_file;     // --key (TRYON_KEY): its PEM private key
  std::string server_name;  // --server-name (TRYON_SERVER_NAME): name the certificate must carry
  // Filled by LoadTlsFiles.
  std::string ca_pem, cert_pem, key_pem;
};

// Takes TRYON_TLS, TRYON_CA, TRYON_CERT, TRYON_KEY and TRYON_SERVER_NAME (flags set later win).
void ApplyTlsEnvironment(TlsOptions* tls);

// Checks the combination (--cert and --key together; INVALID_ARGUMENT) and reads the files
// (missing, unreadable, not PEM: FAILED_PRECONDITION naming the flag and the file). Turns TLS on
// when any file or --server-name is given.
absl::Status LoadTlsFiles(TlsOptions* tls);

// Plaintext unless tls.enabled; then TLS with the roots and the client pair that were loaded.
std::shared_ptr<grpc::ChannelCredentials> MakeChannelCredentials(const TlsOptions& tls);

// The target name override (--server-name) as a channel argument.
void ApplyTlsChannelArguments(const TlsOptions& tls, grpc::ChannelArguments* args);

// A line for the user when `status` looks like a TLS mismatch (a connection that was accepted and
// then failed, rather than refused), "" otherwise.
std::string TransportHint(const grpc::Status& status, const TlsOptions& tls);

}  // namespace tryon::client

#pragma once
// Transport security of the gRPC port: start-up validation of the certificate files, the server
// credentials (gRPC's file watcher re-reads the files, so rotation needs no restart), and the
// description of a certificate for the logs.

#include <memory>
#include <string>

#include <grpcpp/security/server_credentials.h>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/server_config.h"

namespace tryon::server {

// The flag combination and the files themselves: present, readable, PEM, the key matching the
// certificate. gRPC's watcher would only log such faults and fail every handshake, so they are
// caught before the port opens. Messages name the flag and the file.
absl::Status ValidateTlsFiles(const TlsFiles& files);

// Credentials for ServerBuilder::AddListeningPort: plaintext when `files` is not enabled,
// otherwise TLS (and mTLS with a client CA) from a FileWatcherCertificateProvider.
std::shared_ptr<grpc::ServerCredentials> MakeServerCredentials(const TlsFiles& files);

// "subject CN=..., serial 1092, valid until 2027-01-01 00:00:00 GMT" of the first certificate in
// a PEM file, for the start-up and SIGHUP logs.
absl::StatusOr<std::string> DescribeCertificateFile(const std::string& path);

// Whether a HOST:PORT listen address only accepts connections from this machine.
bool IsLoopbackListenAddress(const std::string& listen);

}  // namespace tryon::server

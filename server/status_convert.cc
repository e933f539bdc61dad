#include "server/status_convert.h"

namespace tryon::server {

grpc::Status ToGrpcStatus(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()), std::string(status.message()));
}

v1::JobError ToJobError(const grpc::Status& status) {
  v1::JobError error;
  error.set_code(status.error_code());
  error.set_code_name(StatusCodeName(status.error_code()));
  error.set_message(status.error_message());
  return error;
}

std::string StatusCodeName(grpc::StatusCode code) {
  // absl and gRPC share the canonical code numbers and names.
  return absl::StatusCodeToString(static_cast<absl::StatusCode>(code));
}

}  // namespace tryon::server

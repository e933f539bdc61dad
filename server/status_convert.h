#pragma once
// The one place where core's absl::Status becomes grpc::Status (the codes are the same numbers).

#include <string>

#include <grpcpp/support/status.h>

#include "absl/status/status.h"
#include "tryon/v1/tryon.pb.h"

namespace tryon::server {

grpc::Status ToGrpcStatus(const absl::Status& status);
v1::JobError ToJobError(const grpc::Status& status);
// "INVALID_ARGUMENT", "RESOURCE_EXHAUSTED", ... as gRPC names them.
std::string StatusCodeName(grpc::StatusCode code);

}  // namespace tryon::server

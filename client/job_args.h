#pragma once
// Job arguments shared by `tryon run`, `submit` and `bench`: "<job> [flags]" -> a JobRequest.
// Mesh flags take a .obj/.drc file (encoded here, lossless, order-preserving) or `asset:SHA256`
// for an asset uploaded before with `tryon put`.

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/tri_mesh.h"
#include "tryon/v1/tryon.pb.h"

namespace tryon::client {

struct JobArgs {
  v1::JobRequest request;
  std::string output;      // -o: where results go ("" = do not write)
  std::string request_id;  // --request-id (run and submit make one when it is not given)
  bool plain_glb = false;  // --plain-glb: a .glb result without Draco compression
  // Role as the server names it ("source_reference", "target", ...) -> the file given.
  std::vector<std::pair<std::string, std::string>> inputs;
  // transfer --raw-result: the target as loaded here; the results' raw positions go into copies
  // of it (a transfer result has the target's topology).
  std::shared_ptr<const mesh::TriMesh> raw_base;
  // transfer --correspondence-view: where to write it, and the target as loaded here (null when
  // it was sent as an asset).
  std::string correspondence_view;
  std::shared_ptr<const mesh::TriMesh> view_target;
};

// args[0] names the job (transfer, adapt-body, fit). NOT_FOUND carries the help text (--help).
absl::StatusOr<JobArgs> ParseJobArgs(const std::vector<std::string>& args);

std::string JobArgsHelp();

// `--measure NAME=VALUE` flags into a proto map (adapt-body and predict share them).
absl::Status ParseMeasures(const std::vector<std::string>& flags,
                           google::protobuf::Map<std::string, double>* out);

}  // namespace tryon::client

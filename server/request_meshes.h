#pragma once
// Turns a request's MeshInputs into meshes: inline Draco bytes are decoded, assets come from the
// decoded-mesh cache or are decoded once per job however often the request names them. The
// decodes run side by side. Each mesh is named by its role ("target", "source_deformed[2]") and
// checked against the counts the request declares.

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/tri_mesh.h"
#include "core/util/cancel_token.h"
#include "core/util/lru_cache.h"
#include "server/job.h"
#include "tryon/v1/tryon.pb.h"

namespace tryon::server {

using DecodedMeshCache = util::LruCache<std::string, mesh::TriMesh>;

struct NamedMeshInput {
  const v1::MeshInput* input;
  std::string name;
};

struct DecodeStats {
  int64_t bytes_decoded = 0;
  int cache_hits = 0;  // inputs served without a decode (cache, or named twice in the job)
};

// Meshes in the order of `inputs`, shared with the cache (never copied unless a cached asset is
// used under another role name); the first failing input (in that order) names the error.
absl::StatusOr<std::vector<std::shared_ptr<const mesh::TriMesh>>> DecodeRequestMeshes(
    const std::vector<NamedMeshInput>& inputs, const Job::AssetMap& assets, DecodedMeshCache& cache,
    const util::CancelToken& cancel, DecodeStats* stats);

}  // namespace tryon::server

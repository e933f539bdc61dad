#include "server/request_meshes.h"

#include <memory>
#include <unordered_map>

#include "absl/strings/str_cat.h"
#include "core/mesh/draco_codec.h"
#include "core/util/parallel_for.h"

namespace tryon::server {
namespace {

// A decoded float32 mesh held as doubles takes about three times its lossless Draco bytes.
constexpr size_t kDecodedBytesPerDracoByte = 3;

absl::Status CheckDeclaredCounts(const v1::MeshInput& in, const mesh::TriMesh& m) {
  if (in.expected_vertices() > 0 && m.num_vertices() != in.expected_vertices()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "mesh '", m.name, "': decoded ", m.num_vertices(), " vertices but the request declares ",
        in.expected_vertices(), " (was it encoded with point de-duplication?)"));
  }
  if (in.expected_faces() > 0 && m.num_faces() != in.expected_faces()) {
    return absl::InvalidArgumentError(absl::StrCat("mesh '", m.name, "': decoded ", m.num_faces(),
                                                   " faces but the request declares ",
                                                   in.expected_faces()));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<std::vector<std::shared_ptr<const mesh::TriMesh>>> DecodeRequestMeshes(
    const std::vector<NamedMeshInput>& inputs, const Job::AssetMap& assets, DecodedMeshCache& cache,
    const util::CancelToken& cancel, DecodeStats* stats) {
  // One decode task per inline mesh and per distinct asset the cache does not hold.
  struct Task {
    const std::string* bytes;
    std::string name;
    std::string sha;  // empty for inline bytes
    absl::StatusOr<std::shared_ptr<const mesh::TriMesh>> mesh = nullptr;
  };
  std::vector<Task> tasks;
  std::vector<int> task_of(inputs.size(), -1);
  std::unordered_map<std::string, std::shared_ptr<const mesh::TriMesh>> cached;
  std::unordered_map<std::string, int> asset_task;
  for (size_t i = 0; i < inputs.size(); ++i) {
    const v1::MeshInput& in = *inputs[i].input;
    if (in.source_case() != v1::MeshInput::kAssetSha256) {
      task_of[i] = static_cast<int>(tasks.size());
      tasks.push_back({&in.draco(), inputs[i].name, ""});
      continue;
    }
    const std::string& sha = in.asset_sha256();
    if (cached.count(sha) != 0 || asset_task.count(sha) != 0) {
      ++stats->cache_hits;
    } else if (auto hit = cache.Get(sha)) {
      cached[sha] = std::move(hit);
      ++stats->cache_hits;
    } else {
      asset_task[sha] = static_cast<int>(tasks.size());
      tasks.push_back({assets.at(sha).get(), inputs[i].name, sha});  // pinned at admission
    }
    if (auto it = asset_task.find(sha); it != asset_task.end()) task_of[i] = it->second;
  }

  util::ParallelFor(static_cast<int>(tasks.size()), util::HardwareThreads(), [&](int t) {
    if (absl::Status s = cancel.Check(); !s.ok()) {
      tasks[t].mesh = s;
      return;
    }
    auto decoded = mesh::DecodeDraco(*tasks[t].bytes, tasks[t].name);
    if (!decoded.ok()) {
      tasks[t].mesh = decoded.status();
      return;
    }
    tasks[t].mesh = std::make_shared<const mesh::TriMesh>(*std::move(decoded));
  });

  std::vector<std::shared_ptr<const mesh::TriMesh>> meshes;
  meshes.reserve(inputs.size());
  for (size_t i = 0; i < inputs.size(); ++i) {
    if (absl::Status s = cancel.Check(); !s.ok()) return s;  // renaming copies cost ~1 ms each
    std::shared_ptr<const mesh::TriMesh> source;
    if (task_of[i] >= 0) {
      const Task& task = tasks[task_of[i]];
      if (!task.mesh.ok()) return task.mesh.status();
      source = *task.mesh;
    } else {
      source = cached.at(inputs[i].input->asset_sha256());
    }
    if (source->name != inputs[i].name) {
      // A cached asset decoded in another role: error messages must name this role, so this
      // (rare) case pays for a copy; meshes decoded for their role are shared as they are.
      auto renamed = std::make_shared<mesh::TriMesh>(*source);
      renamed->name = inputs[i].name;
      source = std::move(renamed);
    }
    if (absl::Status s = CheckDeclaredCounts(*inputs[i].input, *source); !s.ok()) return s;
    meshes.push_back(std::move(source));
  }
  for (const Task& task : tasks) {
    stats->bytes_decoded += static_cast<int64_t>(task.bytes->size());
    if (!task.sha.empty()) {
      cache.Put(task.sha, *task.mesh, task.bytes->size() * kDecodedBytesPerDracoByte);
    }
  }
  return meshes;
}

}  // namespace tryon::server

#include "core/jobs/transfer_job.h"

#include <cstring>
#include <functional>
#include <string_view>

#include "absl/strings/str_cat.h"
#include "core/geometry/smoothing.h"
#include "core/status_macros.h"

namespace tryon::jobs {
namespace {

uint64_t HashBytes(const void* data, size_t size, uint64_t seed) {
  const std::string_view bytes(static_cast<const char*>(data), size);
  return std::hash<std::string_view>{}(bytes) ^ (seed * 0x9E3779B97F4A7C15ull);
}

uint64_t TargetKey(const mesh::Positions& positions, const mesh::Triangles& faces) {
  const uint64_t h = HashBytes(positions.data(), sizeof(double) * positions.size(), 1);
  return h ^ (HashBytes(faces.data(), sizeof(int32_t) * faces.size(), 2) << 1);
}

bool SameGeometry(const PreparedTarget& cached, const mesh::Positions& positions,
                  const mesh::Triangles& faces) {
  return cached.positions.rows() == positions.rows() && cached.faces.rows() == faces.rows() &&
         std::memcmp(cached.positions.data(), positions.data(),
                     sizeof(double) * positions.size()) == 0 &&
         std::memcmp(cached.faces.data(), faces.data(), sizeof(int32_t) * faces.size()) == 0;
}

mesh::Positions Smooth(const mesh::TriMesh& m, const TransferJobOptions& options) {
  switch (options.smoothing) {
    case Smoothing::kTaubin:
      return geometry::TaubinSmooth(m, {.iterations = options.smoothing_iterations});
    case Smoothing::kHumphrey:
      return geometry::HumphreySmooth(m, {.iterations = options.smoothing_iterations});
    case Smoothing::kNone:
      break;
  }
  return m.positions;
}

double MeanDisplacement(const mesh::Positions& a, const mesh::Positions& b) {
  return a.rows() == 0 ? 0.0 : (a - b).rowwise().norm().mean();
}

}  // namespace

absl::StatusOr<PreparedTransfer> PrepareTransfer(const TransferReferences& references,
                                                 const TransferJobOptions& options,
                                                 PreparedTargetCache* cache, StageRunner& runner) {
  if (references.source_reference == nullptr || references.target == nullptr) {
    return absl::InvalidArgumentError("transfer needs a source_reference and a target mesh");
  }
  if (options.smoothing_iterations < 0 || options.smoothing_iterations > 1000) {
    return absl::InvalidArgumentError(absl::StrCat(
        "smoothing_iterations must be in [0, 1000], got ", options.smoothing_iterations));
  }
  const mesh::TriMesh& source = *references.source_reference;
  const mesh::TriMesh& target_in = *references.target;

  RETURN_IF_ERROR(runner.Run("validate", [&](StageStats& stats) -> absl::Status {
    RETURN_IF_ERROR(mesh::ValidateMesh(source, options.limits));
    RETURN_IF_ERROR(mesh::ValidateMesh(target_in, options.limits));
    RETURN_IF_ERROR(mesh::ValidateSameTopology(source, target_in));
    stats.Set("vertices", target_in.num_vertices());
    stats.Set("faces", target_in.num_faces());
    return absl::OkStatus();
  }));

  PreparedTransfer prepared;
  prepared.references = references;
  prepared.source_reference = source.positions;
  // The target's rest shape for the factorisation: a copy only when smoothing changes it.
  mesh::TriMesh smoothed_target;
  const mesh::TriMesh* target = &target_in;
  if (options.smoothing != Smoothing::kNone) {
    RETURN_IF_ERROR(runner.Run("smooth", [&](StageStats& stats) -> absl::Status {
      prepared.source_reference = Smooth(source, options);
      smoothed_target = target_in;
      smoothed_target.positions = Smooth(target_in, options);
      target = &smoothed_target;
      stats.Set("iterations", options.smoothing_iterations);
      stats.Set("target_mean_shift", MeanDisplacement(target->positions, target_in.positions));
      return absl::OkStatus();
    }));
  }

  RETURN_IF_ERROR(runner.Run("prepare", [&](StageStats& stats) -> absl::Status {
    const uint64_t key = TargetKey(target->positions, target->faces);
    if (cache != nullptr) {
      if (auto cached = cache->Get(key);
          cached != nullptr && SameGeometry(*cached, target->positions, target->faces)) {
        prepared.solver = cached->solver;
        prepared.cache_hit = true;
      }
    }
    if (prepared.solver == nullptr) {
      ASSIGN_OR_RETURN(prepared.solver,
                       transfer::DeformationTransfer::Prepare(*target, {}, runner.cancel()));
      if (cache != nullptr) {
        auto entry = std::make_shared<PreparedTarget>(
            PreparedTarget{target->positions, target->faces, prepared.solver});
        const size_t bytes = prepared.solver->memory_bytes() +
                             sizeof(double) * target->positions.size() +
                             sizeof(int32_t) * target->faces.size();
        cache->Put(key, std::move(entry), bytes);
      }
    }
    stats.Set("cache_hit", prepared.cache_hit ? 1 : 0);
    stats.Set("components", prepared.solver->num_components());
    return absl::OkStatus();
  }));
  prepared.quality.emplace_back("target_cache_hit", prepared.cache_hit ? 1 : 0);
  prepared.quality.emplace_back("components", prepared.solver->num_components());
  return prepared;
}

absl::StatusOr<TransferJobOutput> ApplyTransfer(const PreparedTransfer& prepared,
                                                const std::vector<MeshPtr>& source_deformed,
                                                const TransferJobOptions& options,
                                                StageRunner& runner) {
  if (source_deformed.empty()) {
    return absl::InvalidArgumentError("transfer needs at least one source_deformed mesh");
  }
  const mesh::TriMesh& source = *prepared.references.source_reference;
  const mesh::TriMesh& target = *prepared.references.target;
  TransferJobOutput output;
  RETURN_IF_ERROR(runner.Run("transfer", [&](StageStats& stats) -> absl::Status {
    double mean_motion = 0;
    for (size_t i = 0; i < source_deformed.size(); ++i) {
      RETURN_IF_ERROR(runner.cancel().Check());
      if (source_deformed[i] == nullptr) {
        return absl::InvalidArgumentError(absl::StrCat("source_deformed[", i, "] is missing"));
      }
      const mesh::TriMesh& pose = *source_deformed[i];
      RETURN_IF_ERROR(mesh::ValidateMesh(pose, options.limits));
      RETURN_IF_ERROR(mesh::ValidateSameTopology(source, pose));
      ASSIGN_OR_RETURN(mesh::Positions solved,
                       prepared.solver->ApplySameTopology(prepared.source_reference, pose.positions,
                                                          runner.cancel()));
      mesh::TriMesh result = target;  // keeps faces, UVs, labels, attributes, metadata
      result.name = source_deformed.size() == 1 ? "result" : absl::StrCat("result_", i);
      mean_motion += MeanDisplacement(solved, target.positions);
      result.positions = std::move(solved);
      result.normals.resize(0, 3);  // stale after the deformation
      output.results.push_back(std::move(result));
      runner.observer().OnProgress(static_cast<double>(i + 1) / source_deformed.size(),
                                   absl::StrCat("pose ", i + 1, " of ", source_deformed.size()));
    }
    stats.Set("poses", static_cast<double>(source_deformed.size()));
    output.quality.emplace_back("mean_vertex_motion",
                                mean_motion / static_cast<double>(source_deformed.size()));
    return absl::OkStatus();
  }));
  output.quality.insert(output.quality.end(), prepared.quality.begin(), prepared.quality.end());
  return output;
}

absl::StatusOr<TransferJobOutput> RunTransferJob(const TransferJobInput& input,
                                                 const TransferJobOptions& options,
                                                 PreparedTargetCache* cache, StageRunner& runner) {
  if (input.source_deformed.empty()) {
    return absl::InvalidArgumentError("transfer needs at least one source_deformed mesh");
  }
  ASSIGN_OR_RETURN(PreparedTransfer prepared,
                   PrepareTransfer(input.references, options, cache, runner));
  return ApplyTransfer(prepared, input.source_deformed, options, runner);
}

}  // namespace tryon::jobs

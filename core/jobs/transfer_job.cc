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

absl::StatusOr<TransferJobOutput> RunTransferJob(const TransferJobInput& input,
                                                 const TransferJobOptions& options,
                                                 PreparedTargetCache* cache, StageRunner& runner) {
  if (input.source_deformed.empty()) {
    return absl::InvalidArgumentError("transfer needs at least one source_deformed mesh");
  }
  if (options.smoothing_iterations < 0 || options.smoothing_iterations > 1000) {
    return absl::InvalidArgumentError(absl::StrCat(
        "smoothing_iterations must be in [0, 1000], got ", options.smoothing_iterations));
  }

  RETURN_IF_ERROR(runner.Run("validate", [&](StageStats& stats) -> absl::Status {
    RETURN_IF_ERROR(mesh::ValidateMesh(input.source_reference, options.limits));
    RETURN_IF_ERROR(mesh::ValidateMesh(input.target, options.limits));
    for (const mesh::TriMesh& pose : input.source_deformed) {
      RETURN_IF_ERROR(runner.cancel().Check());
      RETURN_IF_ERROR(mesh::ValidateMesh(pose, options.limits));
      RETURN_IF_ERROR(mesh::ValidateSameTopology(input.source_reference, pose));
    }
    RETURN_IF_ERROR(mesh::ValidateSameTopology(input.source_reference, input.target));
    stats.Set("vertices", input.target.num_vertices());
    stats.Set("faces", input.target.num_faces());
    stats.Set("poses", static_cast<double>(input.source_deformed.size()));
    return absl::OkStatus();
  }));

  mesh::Positions source_reference = input.source_reference.positions;
  mesh::TriMesh target = input.target;
  if (options.smoothing != Smoothing::kNone) {
    RETURN_IF_ERROR(runner.Run("smooth", [&](StageStats& stats) -> absl::Status {
      source_reference = Smooth(input.source_reference, options);
      target.positions = Smooth(input.target, options);
      stats.Set("iterations", options.smoothing_iterations);
      stats.Set("target_mean_shift", MeanDisplacement(target.positions, input.target.positions));
      return absl::OkStatus();
    }));
  }

  std::shared_ptr<const transfer::DeformationTransfer> solver;
  bool cache_hit = false;
  RETURN_IF_ERROR(runner.Run("prepare", [&](StageStats& stats) -> absl::Status {
    const uint64_t key = TargetKey(target.positions, target.faces);
    if (cache != nullptr) {
      if (auto cached = cache->Get(key);
          cached != nullptr && SameGeometry(*cached, target.positions, target.faces)) {
        solver = cached->solver;
        cache_hit = true;
      }
    }
    if (solver == nullptr) {
      ASSIGN_OR_RETURN(solver, transfer::DeformationTransfer::Prepare(target, {}, runner.cancel()));
      if (cache != nullptr) {
        auto entry = std::make_shared<PreparedTarget>(
            PreparedTarget{target.positions, target.faces, solver});
        const size_t bytes = solver->memory_bytes() + sizeof(double) * target.positions.size() +
                             sizeof(int32_t) * target.faces.size();
        cache->Put(key, std::move(entry), bytes);
      }
    }
    stats.Set("cache_hit", cache_hit ? 1 : 0);
    stats.Set("components", solver->num_components());
    return absl::OkStatus();
  }));

  TransferJobOutput output;
  RETURN_IF_ERROR(runner.Run("transfer", [&](StageStats& stats) -> absl::Status {
    double mean_motion = 0;
    for (size_t i = 0; i < input.source_deformed.size(); ++i) {
      RETURN_IF_ERROR(runner.cancel().Check());
      ASSIGN_OR_RETURN(mesh::Positions solved,
                       solver->ApplySameTopology(
                           source_reference, input.source_deformed[i].positions, runner.cancel()));
      mesh::TriMesh result = input.target;  // keeps faces, UVs, labels, attributes, metadata
      result.name = input.source_deformed.size() == 1 ? "result" : absl::StrCat("result_", i);
      mean_motion += MeanDisplacement(solved, input.target.positions);
      result.positions = std::move(solved);
      result.normals.resize(0, 3);  // stale after the deformation
      output.results.push_back(std::move(result));
      runner.observer().OnProgress(
          static_cast<double>(i + 1) / input.source_deformed.size(),
          absl::StrCat("pose ", i + 1, " of ", input.source_deformed.size()));
    }
    stats.Set("poses", static_cast<double>(input.source_deformed.size()));
    output.quality.emplace_back("mean_vertex_motion",
                                mean_motion / static_cast<double>(input.source_deformed.size()));
    return absl::OkStatus();
  }));
  output.quality.emplace_back("target_cache_hit", cache_hit ? 1 : 0);
  output.quality.emplace_back("components", solver->num_components());
  return output;
}

}  // namespace tryon::jobs

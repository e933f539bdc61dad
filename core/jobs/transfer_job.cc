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

mesh::Positions Smooth(const mesh::TriMesh& m, Smoothing smoothing,
                       const TransferJobOptions& options) {
  switch (smoothing) {
    case Smoothing::kTaubin:
      return geometry::TaubinSmooth(m, {.iterations = options.smoothing_iterations});
    case Smoothing::kHumphrey:
      return geometry::HumphreySmooth(m, {.iterations = options.smoothing_iterations});
    case Smoothing::kDefault:
    case Smoothing::kNone:
      break;
  }
  return m.positions;
}

double MeanDisplacement(const mesh::Positions& a, const mesh::Positions& b) {
  return a.rows() == 0 ? 0.0 : (a - b).rowwise().norm().mean();
}

// `*storage` becomes `m` with `positions`; returns storage.
const mesh::TriMesh* WithPositions(const mesh::TriMesh& m, const mesh::Positions& positions,
                                   mesh::TriMesh* storage) {
  *storage = m;
  storage->positions = positions;
  return storage;
}

bool SameTopology(const mesh::TriMesh& a, const mesh::TriMesh& b) {
  return a.num_vertices() == b.num_vertices() && a.faces.rows() == b.faces.rows() &&
         a.faces == b.faces;
}

Smoothing EffectiveSmoothing(TransferMode mode, Smoothing requested) {
  if (requested != Smoothing::kDefault) return requested;
  return mode == TransferMode::kPattern ? Smoothing::kHumphrey : Smoothing::kNone;
}

const char* ModeName(TransferMode mode) {
  switch (mode) {
    case TransferMode::kSameTopology:
      return "same_topology";
    case TransferMode::kPattern:
      return "pattern";
    case TransferMode::kMarkers:
      return "markers";
    case TransferMode::kAuto:
      break;
  }
  return "auto";
}

}  // namespace

TransferMode ResolveTransferMode(const TransferReferences& references, TransferMode requested) {
  if (requested != TransferMode::kAuto) return requested;
  const bool patterns =
      references.source_pattern != nullptr || references.target_pattern != nullptr;
  if (!patterns && references.markers.empty() &&
      SameTopology(*references.source_reference, *references.target)) {
    return TransferMode::kSameTopology;
  }
  if (!patterns && !references.markers.empty()) return TransferMode::kMarkers;
  return TransferMode::kPattern;
}

absl::StatusOr<PreparedTransfer> PrepareTransfer(const TransferReferences& references,
                                                 const TransferJobOptions& options,
                                                 const TransferCaches& caches,
                                                 StageRunner& runner) {
  if (references.source_reference == nullptr || references.target == nullptr) {
    return absl::InvalidArgumentError("transfer needs a source_reference and a target mesh");
  }
  if (options.smoothing_iterations < 0 || options.smoothing_iterations > 1000) {
    return absl::InvalidArgumentError(absl::StrCat(
        "smoothing_iterations must be in [0, 1000], got ", options.smoothing_iterations));
  }
  const mesh::TriMesh& source = *references.source_reference;
  const mesh::TriMesh& target_in = *references.target;
  PreparedTransfer prepared;
  prepared.references = references;

  RETURN_IF_ERROR(runner.Run("validate", [&](StageStats& stats) -> absl::Status {
    RETURN_IF_ERROR(mesh::ValidateMesh(source, options.limits));
    RETURN_IF_ERROR(mesh::ValidateMesh(target_in, options.limits));
    prepared.mode = ResolveTransferMode(references, options.mode);
    if (prepared.mode == TransferMode::kSameTopology) {
      RETURN_IF_ERROR(mesh::ValidateSameTopology(source, target_in));
    } else if (prepared.mode == TransferMode::kMarkers && references.markers.empty()) {
      return absl::InvalidArgumentError("the markers mode needs at least one marker pair");
    } else if (prepared.mode == TransferMode::kPattern && options.mode == TransferMode::kAuto) {
      // Chosen because the topologies differ: say so when the pattern mode cannot run either.
      for (const mesh::TriMesh* m : {&source, &target_in}) {
        const bool has_pattern = m == &source ? references.source_pattern != nullptr
                                              : references.target_pattern != nullptr;
        if (!has_pattern && (!m->has_uvs() || !m->has_face_labels())) {
          return absl::InvalidArgumentError(absl::StrCat(
              "source_reference '", source.name, "' (", source.num_vertices(),
              " vertices) and target '", target_in.name, "' (", target_in.num_vertices(),
              " vertices) differ in topology, and mesh '", m->name, "' has no ",
              m->has_uvs() ? "panel labels" : "UVs",
              " for the pattern mode: send marker pairs (markers mode), garments with UVs and "
              "panel labels, or meshes that share topology"));
        }
      }
    }
    for (const MeshPtr& p : {references.source_pattern, references.target_pattern}) {
      if (p != nullptr) RETURN_IF_ERROR(mesh::ValidateMesh(*p, options.limits));
    }
    stats.Set("vertices", target_in.num_vertices());
    stats.Set("faces", target_in.num_faces());
    stats.Set("source_vertices", source.num_vertices());
    stats.Set("source_faces", source.num_faces());
    return absl::OkStatus();
  }));
  prepared.quality.emplace_back(absl::StrCat("mode_", ModeName(prepared.mode)), 1);

  prepared.source_reference = source.positions;
  prepared.target_reference = target_in.positions;
  const Smoothing smoothing = EffectiveSmoothing(prepared.mode, options.smoothing);
  if (smoothing != Smoothing::kNone) {
    RETURN_IF_ERROR(runner.Run("smooth", [&](StageStats& stats) -> absl::Status {
      prepared.source_reference = Smooth(source, smoothing, options);
      prepared.target_reference = Smooth(target_in, smoothing, options);
      stats.Set("iterations", options.smoothing_iterations);
      stats.Set("target_mean_shift",
                MeanDisplacement(prepared.target_reference, target_in.positions));
      return absl::OkStatus();
    }));
  }
  // The references as the solves see them: the meshes themselves, or copies with the smoothed
  // positions when smoothing changed them.
  const bool smoothed = smoothing != Smoothing::kNone;
  mesh::TriMesh smoothed_target, smoothed_source;
  const mesh::TriMesh* target =
      smoothed ? WithPositions(target_in, prepared.target_reference, &smoothed_target) : &target_in;

  if (prepared.mode != TransferMode::kSameTopology) {
    const mesh::TriMesh* source_ref =
        smoothed ? WithPositions(source, prepared.source_reference, &smoothed_source) : &source;
    CorrespondenceInputs inputs;
    inputs.source_reference = source_ref;
    inputs.target = target;
    inputs.use_pattern = prepared.mode == TransferMode::kPattern;
    inputs.source_pattern = references.source_pattern.get();
    inputs.target_pattern = references.target_pattern.get();
    inputs.markers = references.markers;
    const CorrespondenceKey key = MakeCorrespondenceKey(inputs, options.correspondence);
    std::shared_ptr<const PreparedCorrespondence> built;
    if (caches.correspondences != nullptr) built = caches.correspondences->Get(key);
    if (built != nullptr) {
      prepared.cache_hit = true;
      RETURN_IF_ERROR(runner.Run("prepare", [&](StageStats& stats) -> absl::Status {
        stats.Set("cache_hit", 1);
        stats.Set("components", built->transfer->deformation_transfer().num_components());
        return absl::OkStatus();
      }));
    } else {
      ASSIGN_OR_RETURN(PreparedCorrespondence fresh,
                       BuildCorrespondence(inputs, options.correspondence, runner));
      built = std::make_shared<const PreparedCorrespondence>(std::move(fresh));
      if (caches.correspondences != nullptr) {
        caches.correspondences->Put(key, built,
                                    built->transfer->memory_bytes() + built->view->memory_bytes());
      }
    }
    prepared.correspondence = built->transfer;
    prepared.quality.insert(prepared.quality.end(), built->quality.begin(), built->quality.end());
    prepared.warnings = built->warnings;
    prepared.view = built->view;
    prepared.quality.emplace_back("correspondence_cache_hit", prepared.cache_hit ? 1 : 0);
    prepared.quality.emplace_back("components",
                                  prepared.correspondence->deformation_transfer().num_components());
    return prepared;
  }

  PreparedTargetCache* cache = caches.targets;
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
      absl::StatusOr<mesh::Positions> solved =
          prepared.solver != nullptr
              ? prepared.solver->ApplySameTopology(prepared.source_reference, pose.positions,
                                                   runner.cancel())
              : prepared.correspondence->Apply(prepared.source_reference, pose.positions,
                                               runner.cancel());
      if (!solved.ok()) return solved.status();
      mesh::TriMesh result = target;  // keeps faces, UVs, labels, attributes, metadata
      result.name = source_deformed.size() == 1 ? "result" : absl::StrCat("result_", i);
      mean_motion += MeanDisplacement(*solved, target.positions);
      result.positions = *std::move(solved);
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
  output.warnings = prepared.warnings;
  if (options.correspondence_view) output.view = prepared.view;
  return output;
}

absl::StatusOr<TransferJobOutput> RunTransferJob(const TransferJobInput& input,
                                                 const TransferJobOptions& options,
                                                 const TransferCaches& caches,
                                                 StageRunner& runner) {
  if (input.source_deformed.empty()) {
    return absl::InvalidArgumentError("transfer needs at least one source_deformed mesh");
  }
  ASSIGN_OR_RETURN(PreparedTransfer prepared,
                   PrepareTransfer(input.references, options, caches, runner));
  return ApplyTransfer(prepared, input.source_deformed, options, runner);
}

}  // namespace tryon::jobs

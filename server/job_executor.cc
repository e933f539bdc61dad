#include "server/job_executor.h"

#include <algorithm>
#include <bit>
#include <cstring>
#include <future>
#include <optional>
#include <string>
#include <vector>

#include <google/protobuf/util/json_util.h>
#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "core/body/gltf_skin.h"
#include "core/body/template_file.h"
#include "core/geometry/mesh_normals.h"
#include "core/jobs/adapt_body_job.h"
#include "core/jobs/fit_job.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/gltf_codec.h"
#include "core/pattern/panel_pairing.h"
#include "core/status_macros.h"
#include "core/util/parallel_for.h"
#include "server/status_convert.h"

namespace tryon::server {
namespace {

double MsSince(Job::Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Job::Clock::now() - start).count();
}

// A job's warnings for the user: in the result and in the log, with the job id.
void AddWarnings(const Job& job, const std::vector<std::string>& warnings, v1::JobResult* result) {
  for (const std::string& warning : warnings) {
    spdlog::warn("job {}: {}", job.id(), warning);
    result->add_warnings(warning);
  }
}

// Publishes stage reports as events, logs them with the job id and records their durations.
class EventObserver : public jobs::JobObserver {
 public:
  EventObserver(Job& job, Metrics& metrics) : job_(job), metrics_(metrics) {}

  void OnStageStarted(std::string_view name) override {
    v1::JobEvent event;
    event.mutable_stage_started()->set_name(std::string(name));
    job_.Publish(std::move(event));
  }

  void OnStageFinished(const jobs::StageReport& report) override {
    v1::JobEvent event;
    v1::StageTiming* timing = event.mutable_stage_finished();
    timing->set_name(report.name);
    timing->set_wall_ms(report.wall_ms);
    timing->set_cpu_ms(report.cpu_ms);
    std::string stats;
    for (const auto& [key, value] : report.stats) {
      (*timing->mutable_stats())[key] = value;
      absl::StrAppend(&stats, " ", key, "=", value);
    }
    spdlog::info("job {} stage {} {:.1f} ms (cpu {:.1f} ms){}", job_.id(), report.name,
                 report.wall_ms, report.cpu_ms, stats);
    metrics_.StageFinished(job_.type(), report.name, report.wall_ms / 1e3);
    job_.Publish(std::move(event));
  }

  void OnProgress(double fraction, std::string_view message) override {
    v1::JobEvent event;
    event.mutable_progress()->set_fraction(fraction);
    event.mutable_progress()->set_message(std::string(message));
    job_.Publish(std::move(event));
  }

 private:
  Job& job_;
  Metrics& metrics_;
};

pattern::PanelMerge MergeFromProto(const v1::PanelMerge& m) {
  pattern::PanelMerge merge;
  merge.members.assign(m.members().begin(), m.members().end());
  merge.merged_label = m.merged_label();
  return merge;
}

pattern::PanelSplit SplitFromProto(const v1::PanelSplit& s) {
  pattern::PanelSplit split;
  split.label = s.label();
  if (s.has_point_x()) split.point.x() = s.point_x();
  if (s.has_point_y()) split.point.y() = s.point_y();
  if (s.has_normal_x() || s.has_normal_y()) split.normal = {s.normal_x(), s.normal_y()};
  split.positive_label = s.positive_label();
  split.negative_label = s.negative_label();
  return split;
}

// The request's merges and splits; the pattern code checks the labels against the patterns.
absl::StatusOr<pattern::PairingOptions> PairingFromProto(const v1::PatternOptions& p) {
  pattern::PairingOptions pairing;
  for (const auto& m : p.source_merges()) pairing.source_merges.push_back(MergeFromProto(m));
  for (const auto& m : p.target_merges()) pairing.target_merges.push_back(MergeFromProto(m));
  for (const auto& s : p.source_splits()) pairing.source_splits.push_back(SplitFromProto(s));
  for (const auto& s : p.target_splits()) pairing.target_splits.push_back(SplitFromProto(s));
  for (const auto* splits : {&pairing.source_splits, &pairing.target_splits}) {
    for (const pattern::PanelSplit& s : *splits) {
      if (!s.point.allFinite() || !s.normal.allFinite()) {
        return absl::InvalidArgumentError(
            absl::StrCat("pattern: the split of '", s.label, "' has a non-finite point or normal"));
      }
    }
  }
  return pairing;
}

// The request's ICP options over the core's defaults (every zero is a default), checked by the
// core's own rules before any mesh is decoded.
absl::Status IcpFromProto(const v1::IcpOptions& p, jobs::CorrespondenceOptions* options) {
  correspondence::NonRigidIcpOptions& icp = options->icp;
  switch (p.fourth_vertices()) {
    case v1::FOURTH_VERTICES_UNKNOWNS:
      options->fourth_vertices = correspondence::FourthVertices::kUnknowns;
      break;
    case v1::FOURTH_VERTICES_LAGGED:
      options->fourth_vertices = correspondence::FourthVertices::kFromPositions;
      break;
    case v1::FOURTH_VERTICES_AUTO:
      options->fourth_vertices.reset();
      break;
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("icp.fourth_vertices: unknown value ", p.fourth_vertices()));
  }
  auto set = [](double value, double* field) {
    if (value != 0) *field = value;
  };
  set(p.smoothness_weight(), &icp.smoothness_weight);
  set(p.identity_weight(), &icp.identity_weight);
  set(p.closest_weight_start(), &icp.closest_weight_start);
  set(p.closest_weight_end(), &icp.closest_weight_end);
  if (p.closest_weight_steps() != 0) icp.closest_weight_steps = p.closest_weight_steps();
  if (p.iterations_per_step() != 0) icp.iterations_per_step = p.iterations_per_step();
  // Zero steps means the default here, so a request cannot ask for none: the rule is [1, 100].
  if (p.closest_weight_steps() < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("icp.closest_weight_steps = ", p.closest_weight_steps(),
                     " must be in [1, 100] (0 = the default, 4)"));
  }
  if (absl::Status s = correspondence::ValidateNonRigidIcpOptions(icp); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("icp: ", s.message()));
  }
  return absl::OkStatus();
}

// How results are encoded: lossless (the default) skips Draco's entropy coding, 3 ms less on
// the critical path of a 100k-triangle job for 15% more bytes; quantized results asked for size.
mesh::DracoEncodeOptions ResultEncodeOptions(const Job& job) {
  mesh::DracoEncodeOptions options;
  options.position_quantization_bits = job.request().output().position_quantization_bits();
  options.compress_attributes = options.position_quantization_bits != 0;
  return options;
}

bool WantsGlb(const Job& job) { return job.request().output().format() == v1::MESH_FORMAT_GLB; }

// MESH_FORMAT_GLB: a result mesh as a .glb, with normals (a deformed result has none: the
// transfer drops the stale ones) so a viewer shades it.
absl::StatusOr<std::string> EncodeResultGlb(const mesh::TriMesh& m, const Job& job,
                                            const mesh::GlbSkin* skin = nullptr,
                                            const mesh::TriMesh* beside = nullptr) {
  mesh::GlbOptions options;
  options.draco = !job.request().output().glb_uncompressed();
  if (const int bits = job.request().output().position_quantization_bits(); bits > 0) {
    options.position_quantization_bits = bits;
  }
  std::optional<mesh::TriMesh> shaded_beside;
  if (beside != nullptr && !beside->has_normals()) {
    shaded_beside = *beside;
    shaded_beside->normals = geometry::VertexNormals(beside->positions, beside->faces);
    beside = &*shaded_beside;
  }
  if (m.has_normals()) return mesh::EncodeGlb(m, options, skin, beside);
  mesh::TriMesh shaded = m;
  shaded.normals = geometry::VertexNormals(m.positions, m.faces);
  return mesh::EncodeGlb(shaded, options, skin, beside);
}

// MESH_FORMAT_GLB: the job's figures (the result without its meshes, in the API's JSON, with the
// stage timings) set as every .glb's extras, so the file tells how it was made.
absl::Status StampGlbExtras(const Job& job, v1::JobResult& result) {
  v1::JobResult figures = result;
  figures.clear_meshes();
  figures.clear_correspondence();
  *figures.mutable_stages() = job.Snapshot(false).stages();
  std::string json;
  google::protobuf::util::JsonPrintOptions print;
  print.preserve_proto_field_names = true;
  if (!google::protobuf::util::MessageToJsonString(figures, &json, print).ok()) {
    return absl::InternalError("the job's figures could not be written as JSON");
  }
  const std::string extras = absl::StrCat(R"({"tryon":{"job_id":")", job.id(), R"(","job_type":")",
                                          job.type(), R"(","result":)", json, "}}");
  for (v1::MeshOutput& out : *result.mutable_meshes()) {
    if (out.glb().empty()) continue;
    ASSIGN_OR_RETURN(std::string stamped, mesh::WithGlbExtras(out.glb(), extras));
    out.set_glb(std::move(stamped));
  }
  return absl::OkStatus();
}

// OutputOptions.raw_positions: x y z float32 little-endian per vertex, in vertex order.
std::string RawPositions(const mesh::Positions& positions) {
  static_assert(std::endian::native == std::endian::little, "raw_positions is little-endian");
  std::string bytes(static_cast<size_t>(positions.rows()) * 3 * sizeof(float), '\0');
  char* out = bytes.data();
  for (Eigen::Index v = 0; v < positions.rows(); ++v) {
    for (int k = 0; k < 3; ++k, out += sizeof(float)) {
      const float value = static_cast<float>(positions(v, k));
      std::memcpy(out, &value, sizeof(float));
    }
  }
  return bytes;
}

}  // namespace

void JobExecutor::Execute(const std::shared_ptr<Job>& job) {
  const double queue_ms = MsSince(job->submitted_at());
  metrics_.QueueWait(queue_ms / 1e3);
  spdlog::info("job {} started after {:.1f} ms in queue", job->id(), queue_ms);
  const auto start = Job::Clock::now();

  EventObserver observer(*job, metrics_);
  jobs::StageRunner runner(observer, job->cancel_token());
  v1::JobResult result;
  grpc::Status status;
  try {
    if (job->request().has_adapt_body()) {
      status = RunAdaptBody(*job, runner, &result);
    } else if (job->request().has_fit()) {
      status = RunFit(*job, runner, &result);
    } else {
      status = RunTransfer(*job, runner, &result);
    }
  } catch (const std::bad_alloc&) {
    status = grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                          "out of memory while running the job; send smaller meshes");
  } catch (const std::exception& e) {
    status = grpc::Status(grpc::StatusCode::INTERNAL, absl::StrCat("job failed: ", e.what()));
  }
  // A job stopped by its token reports why, whatever stage noticed it.
  if (!status.ok() && !job->cancel_token().Check().ok()) {
    status = ToGrpcStatus(job->cancel_token().Check());
  }
  const double run_ms = MsSince(start);
  result.set_queue_ms(queue_ms);
  result.set_run_ms(run_ms);
  if (status.ok() && WantsGlb(*job)) status = ToGrpcStatus(StampGlbExtras(*job, result));
  const std::string code = StatusCodeName(status.error_code());
  metrics_.JobFinished(job->type(), code, run_ms / 1e3, job->tenant());
  if (status.ok()) {
    spdlog::info("job {} succeeded in {:.1f} ms", job->id(), run_ms);
  } else {
    spdlog::warn("job {} ended {} after {:.1f} ms: {}", job->id(), code, run_ms,
                 status.error_message());
  }
  job->Finish(status, std::move(result));
}

grpc::Status JobExecutor::RunTransfer(Job& job, jobs::StageRunner& runner, v1::JobResult* result) {
  const v1::TransferJob& request = job.request().transfer();
  jobs::TransferJobOptions options;
  options.limits = limits_;
  switch (request.options().smoothing()) {
    case v1::SMOOTHING_NONE:
      options.smoothing = jobs::Smoothing::kNone;
      break;
    case v1::SMOOTHING_TAUBIN:
      options.smoothing = jobs::Smoothing::kTaubin;
      break;
    case v1::SMOOTHING_HUMPHREY:
      options.smoothing = jobs::Smoothing::kHumphrey;
      break;
    default:
      options.smoothing = jobs::Smoothing::kDefault;
  }
  if (request.options().smoothing_iterations() > 0) {
    options.smoothing_iterations = request.options().smoothing_iterations();
  }
  switch (request.mode()) {
    case v1::TRANSFER_MODE_SAME_TOPOLOGY:
      options.mode = jobs::TransferMode::kSameTopology;
      break;
    case v1::TRANSFER_MODE_PATTERN:
      options.mode = jobs::TransferMode::kPattern;
      break;
    case v1::TRANSFER_MODE_MARKERS:
      options.mode = jobs::TransferMode::kMarkers;
      break;
    default:
      options.mode = jobs::TransferMode::kAuto;
  }
  if (request.source_deformed_size() == 0) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        "transfer needs at least one source_deformed mesh");
  }
  if (auto pairing = PairingFromProto(request.pattern()); pairing.ok()) {
    options.correspondence.pairing = *std::move(pairing);
  } else {
    return ToGrpcStatus(pairing.status());
  }
  if (absl::Status s = IcpFromProto(request.icp(), &options.correspondence); !s.ok()) {
    return ToGrpcStatus(s);
  }
  options.correspondence_view = request.correspondence_view();
  options.correspondence.pattern_uv_tolerance = request.pattern().uv_tolerance();
  if (!(options.correspondence.pattern_uv_tolerance >= 0)) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        "pattern.uv_tolerance must be >= 0 (0 = the default)");
  }

  // The references first: the target's factorisation (phase 1) needs only them, so the poses
  // decode on another thread meanwhile and their decode time hides behind it.
  jobs::TransferReferences references;
  absl::Status decoded = runner.Run("decode", [&](jobs::StageStats& stats) -> absl::Status {
    DecodeStats decode_stats;
    std::vector<NamedMeshInput> inputs = {{&request.source_reference(), "source_reference"},
                                          {&request.target(), "target"}};
    if (request.has_source_pattern())
      inputs.push_back({&request.source_pattern(), "source_pattern"});
    if (request.has_target_pattern())
      inputs.push_back({&request.target_pattern(), "target_pattern"});
    auto meshes =
        DecodeRequestMeshes(inputs, job.assets(), decoded_cache_, runner.cancel(), &decode_stats);
    if (!meshes.ok()) return meshes.status();
    references.source_reference = (*meshes)[0];
    references.target = (*meshes)[1];
    size_t next = 2;
    if (request.has_source_pattern()) references.source_pattern = (*meshes)[next++];
    if (request.has_target_pattern()) references.target_pattern = (*meshes)[next++];
    for (const v1::Marker& m : request.markers()) {
      references.markers.push_back({m.source(), m.target()});
    }
    stats.Set("bytes", static_cast<double>(decode_stats.bytes_decoded));
    stats.Set("meshes", static_cast<double>(inputs.size()));
    stats.Set("cache_hits", decode_stats.cache_hits);
    return absl::OkStatus();
  });
  if (!decoded.ok()) return ToGrpcStatus(decoded);

  struct DecodedPoses {
    absl::StatusOr<std::vector<jobs::MeshPtr>> meshes;
    DecodeStats stats;
    double wall_ms = 0;
    // The first result's Draco layout: the target as ApplyTransfer leaves it but for the
    // positions. Made here, beside the factorisation, it leaves the encode stage only the
    // positions and Draco's coder (2-3 ms less at 100k triangles).
    std::unique_ptr<mesh::DracoResultEncoder> result_encoder;
  };
  std::future<DecodedPoses> poses_future = std::async(std::launch::async, [&] {
    const auto start = Job::Clock::now();
    std::vector<NamedMeshInput> inputs;
    for (int i = 0; i < request.source_deformed_size(); ++i) {
      inputs.push_back(
          {&request.source_deformed(i), request.source_deformed_size() == 1
                                            ? std::string("source_deformed")
                                            : absl::StrCat("source_deformed[", i, "]")});
    }
    DecodedPoses out;
    out.meshes =
        DecodeRequestMeshes(inputs, job.assets(), decoded_cache_, job.cancel_token(), &out.stats);
    out.wall_ms = MsSince(start);
    if (out.meshes.ok() && !job.request().output().raw_positions() && !WantsGlb(job) &&
        job.cancel_token().Check().ok()) {
      mesh::TriMesh topology = *references.target;
      topology.normals.resize(0, 3);  // ApplyTransfer drops them from the results
      if (auto encoder = mesh::DracoResultEncoder::Create(topology, ResultEncodeOptions(job));
          encoder.ok()) {
        out.result_encoder = *std::move(encoder);
      }  // else the encode stage reports the error from EncodeDraco
    }
    return out;
  });
  // Joins the decode thread on every path out (std::future from std::async waits on destruction,
  // but an explicit wait keeps the order obvious).
  struct JoinOnExit {
    std::future<DecodedPoses>& f;
    ~JoinOnExit() {
      if (f.valid()) f.wait();
    }
  } join{poses_future};

  auto prepared = jobs::PrepareTransfer(
      references, options, {.targets = &solver_cache_, .correspondences = &correspondence_cache_},
      runner);
  if (!prepared.ok()) return ToGrpcStatus(prepared.status());

  std::vector<jobs::MeshPtr> poses;
  std::unique_ptr<mesh::DracoResultEncoder> result_encoder;
  absl::Status poses_decoded =
      runner.Run("decode_poses", [&](jobs::StageStats& stats) -> absl::Status {
        DecodedPoses decoded_poses = poses_future.get();
        if (!decoded_poses.meshes.ok()) return decoded_poses.meshes.status();
        poses = *std::move(decoded_poses.meshes);
        result_encoder = std::move(decoded_poses.result_encoder);
        stats.Set("bytes", static_cast<double>(decoded_poses.stats.bytes_decoded));
        stats.Set("meshes", static_cast<double>(poses.size()));
        stats.Set("cache_hits", decoded_poses.stats.cache_hits);
        stats.Set("decode_ms", decoded_poses.wall_ms);  // overlapped with "prepare"
        return absl::OkStatus();
      });
  if (!poses_decoded.ok()) return ToGrpcStatus(poses_decoded);

  auto output = jobs::ApplyTransfer(*prepared, poses, options, runner);
  if (!output.ok()) return ToGrpcStatus(output.status());
  if (absl::Status s = EncodeResults(output->results, job, runner, result, result_encoder.get());
      !s.ok()) {
    return ToGrpcStatus(s);
  }
  for (const auto& [key, value] : output->quality) (*result->mutable_quality())[key] = value;
  AddWarnings(job, output->warnings, result);
  if (output->view != nullptr) {
    mesh::TriMesh deformed = *references.source_reference;  // its faces, labels and UVs
    deformed.name = "deformed_source";
    deformed.positions = output->view->deformed_source;
    deformed.normals.resize(0, 3);
    auto bytes = mesh::EncodeDraco(deformed, ResultEncodeOptions(job));
    if (!bytes.ok()) return ToGrpcStatus(bytes.status());
    v1::CorrespondenceView* view = result->mutable_correspondence();
    v1::MeshOutput* out = view->mutable_deformed_source();
    out->set_name(deformed.name);
    out->set_draco(*std::move(bytes));
    out->set_num_vertices(deformed.num_vertices());
    out->set_num_faces(deformed.num_faces());
    for (const correspondence::TrianglePair& p : output->view->pairs) {
      view->add_source_faces(p.source_face);
      view->add_target_faces(p.target_face);
    }
  }
  return grpc::Status::OK;
}

absl::Status JobExecutor::EncodeResults(const std::vector<mesh::TriMesh>& meshes, const Job& job,
                                        jobs::StageRunner& runner, v1::JobResult* result,
                                        mesh::DracoResultEncoder* prepared,
                                        const mesh::TriMesh* beside) {
  const mesh::DracoEncodeOptions encode_options = ResultEncodeOptions(job);
  if (job.request().output().raw_positions()) {
    return runner.Run("encode", [&](jobs::StageStats& stats) -> absl::Status {
      int64_t bytes = 0;
      for (const mesh::TriMesh& m : meshes) {
        v1::MeshOutput* out = result->add_meshes();
        out->set_name(m.name);
        out->set_num_vertices(m.num_vertices());
        out->set_num_faces(m.num_faces());
        *out->mutable_positions_f32() = RawPositions(m.positions);
        bytes += static_cast<int64_t>(out->positions_f32().size());
      }
      stats.Set("bytes", static_cast<double>(bytes));
      stats.Set("raw", 1);
      return absl::OkStatus();
    });
  }
  const bool glb = WantsGlb(job);
  return runner.Run("encode", [&](jobs::StageStats& stats) -> absl::Status {
    // One encode per result, side by side: Draco's encoders are single-threaded.
    std::vector<absl::StatusOr<std::string>> encoded(meshes.size(), std::string());
    const bool use_prepared =
        !glb && prepared != nullptr && !meshes.empty() && prepared->Matches(meshes[0]);
    util::ParallelFor(static_cast<int>(meshes.size()), util::HardwareThreads(), [&](int i) {
      encoded[i] = glb                      ? EncodeResultGlb(meshes[i], job, nullptr, beside)
                   : i == 0 && use_prepared ? prepared->Encode(meshes[0])
                                            : mesh::EncodeDraco(meshes[i], encode_options);
    });
    stats.Set(glb ? "glb" : "prepared_layout", glb || use_prepared ? 1 : 0);
    int64_t bytes = 0;
    for (size_t i = 0; i < meshes.size(); ++i) {
      if (!encoded[i].ok()) return encoded[i].status();
      v1::MeshOutput* out = result->add_meshes();
      out->set_name(meshes[i].name);
      out->set_num_vertices(meshes[i].num_vertices());
      out->set_num_faces(meshes[i].num_faces());
      bytes += static_cast<int64_t>(encoded[i]->size());
      if (glb) {
        out->set_glb(*std::move(encoded[i]));
      } else {
        out->set_draco(*std::move(encoded[i]));
      }
    }
    stats.Set("bytes", static_cast<double>(bytes));
    return absl::OkStatus();
  });
}

}  // namespace tryon::server

namespace tryon::server {

grpc::Status JobExecutor::RunAdaptBody(Job& job, jobs::StageRunner& runner, v1::JobResult* result) {
  const v1::AdaptBodyJob& request = job.request().adapt_body();
  std::shared_ptr<const body::BodyAdapter> adapter;
  absl::Status prepared = runner.Run("prepare", [&](jobs::StageStats& stats) -> absl::Status {
    bool prepared_now = false;
    auto found = body_models_.Adapter(request.template_name(), runner.cancel(), &prepared_now);
    if (!found.ok()) return found.status();
    adapter = *std::move(found);
    stats.Set("cache_hit", prepared_now ? 0 : 1);
    stats.Set("vertices", adapter->body_template().mesh.num_vertices());
    return absl::OkStatus();
  });
  if (!prepared.ok()) return ToGrpcStatus(prepared);

  jobs::AdaptBodyJobInput input;
  input.gender = request.gender();
  for (const auto& [name, value] : request.measurements()) input.measurements[name] = value;
  if (request.pose().has_bvh()) {
    input.pose.kind = jobs::BodyPoseRequest::Kind::kBvhFrame;
    input.pose.bvh_text = request.pose().bvh().bvh();
    input.pose.frame = request.pose().bvh().frame();
  } else if (request.pose().has_rotations()) {
    input.pose.kind = jobs::BodyPoseRequest::Kind::kBoneRotations;
    for (const auto& [bone, q] : request.pose().rotations().rotations()) {
      input.pose.rotations[bone] = Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z());
    }
  }
  for (const v1::SilhouetteLevel& level : request.silhouette()) {
    input.silhouette.push_back(
        {level.name(), level.height_mm(), level.front_mm(), level.side_mm()});
  }
  auto predictor = body_models_.Predictor("");
  if (!predictor.ok()) return ToGrpcStatus(predictor.status());
  auto output = jobs::RunAdaptBodyJob(input, *adapter, *predictor, runner);
  if (!output.ok()) return ToGrpcStatus(output.status());

  absl::Status encoded = runner.Run("encode", [&](jobs::StageStats& stats) -> absl::Status {
    v1::MeshOutput* out = result->add_meshes();
    out->set_name("body");
    out->set_num_vertices(output->body.mesh.num_vertices());
    out->set_num_faces(output->body.mesh.num_faces());
    if (WantsGlb(job)) {
      // A rest-pose body carries its skeleton as a glTF skin, so a viewer can pose it; a posed
      // one is the mesh alone (its joints' rest places would bind it twice).
      std::optional<mesh::GlbSkin> skin;
      if (input.pose.kind == jobs::BodyPoseRequest::Kind::kRest) {
        ASSIGN_OR_RETURN(skin, body::GltfSkin(output->body));
      }
      stats.Set("skin", skin ? 1 : 0);
      ASSIGN_OR_RETURN(std::string glb,
                       EncodeResultGlb(output->body.mesh, job, skin ? &*skin : nullptr));
      stats.Set("bytes", static_cast<double>(glb.size()));
      out->set_glb(std::move(glb));
      return absl::OkStatus();
    }
    // The template format: mesh, skin weights and skeleton travel together.
    auto bytes = body::EncodeTemplate(output->body);
    if (!bytes.ok()) return bytes.status();
    stats.Set("bytes", static_cast<double>(bytes->size()));
    out->set_draco(*std::move(bytes));
    return absl::OkStatus();
  });
  if (!encoded.ok()) return ToGrpcStatus(encoded);
  for (const jobs::MeasurementRow& row : output->table) {
    v1::MeasurementValue* m = result->add_measurements();
    m->set_name(row.name);
    m->set_value(row.value);
    m->set_source(!row.in_survey ? "measured" : row.given ? "given" : "predicted");
    m->set_stddev(row.stddev);
    if (row.measured) m->set_measured(*row.measured);
    if (row.measured_at_height) m->set_measured_at_height(*row.measured_at_height);
  }
  for (size_t i = 0; i < output->silhouette_target.size(); ++i) {
    const body::SilhouetteWidth& asked = output->silhouette_target[i];
    v1::SilhouetteResult* level = result->add_silhouette();
    level->set_height_mm(asked.height);
    level->set_front_mm(asked.front_width);
    level->set_side_mm(asked.side_width);
    level->set_front_before_mm(output->silhouette_before[i].front_width);
    level->set_side_before_mm(output->silhouette_before[i].side_width);
    level->set_front_measured_mm(output->silhouette_after[i].front_width);
    level->set_side_measured_mm(output->silhouette_after[i].side_width);
    level->set_legs(asked.legs);
  }
  for (const auto& [key, value] : output->quality) (*result->mutable_quality())[key] = value;
  AddWarnings(job, output->warnings, result);
  return grpc::Status::OK;
}

}  // namespace tryon::server

namespace tryon::server {

grpc::Status JobExecutor::RunFit(Job& job, jobs::StageRunner& runner, v1::JobResult* result) {
  const v1::FitJob& request = job.request().fit();
  jobs::FitJobInput input;
  absl::Status decoded = runner.Run("decode", [&](jobs::StageStats& stats) -> absl::Status {
    DecodeStats decode_stats;
    auto meshes = DecodeRequestMeshes({{&request.reference_body(), "reference_body"},
                                       {&request.garment(), "garment"},
                                       {&request.target_body(), "target_body"}},
                                      job.assets(), decoded_cache_, runner.cancel(), &decode_stats);
    if (!meshes.ok()) return meshes.status();
    input.reference_body = (*meshes)[0];
    input.garment = (*meshes)[1];
    input.target_body = (*meshes)[2];
    stats.Set("bytes", static_cast<double>(decode_stats.bytes_decoded));
    stats.Set("meshes", 3);
    stats.Set("cache_hits", decode_stats.cache_hits);
    return absl::OkStatus();
  });
  if (!decoded.ok()) return ToGrpcStatus(decoded);

  jobs::FitJobOptions options;
  options.limits = limits_;
  options.matching = request.options().matching() == v1::FIT_MATCHING_DESIGN_PRESERVING
                         ? fitting::MatchMode::kDesignPreserving
                         : fitting::MatchMode::kSizePreserving;
  if (request.options().relaxation_steps() != 0) {
    options.relaxation_steps = request.options().relaxation_steps();
  }
  if (request.options().clearance_mm() > 0) options.clearance_mm = request.options().clearance_mm();
  if (request.options().repair_rounds() != 0) {
    options.repair_rounds = std::max(0, request.options().repair_rounds());
  }
  auto output = jobs::RunFitJob(input, options, runner, {.relaxations = &relaxation_cache_});
  if (!output.ok()) return ToGrpcStatus(output.status());
  // MESH_FORMAT_GLB with glb_with_body: the target body beside the garment.
  const mesh::TriMesh* body =
      job.request().output().glb_with_body() ? input.target_body.get() : nullptr;
  if (absl::Status s = EncodeResults({output->garment}, job, runner, result, nullptr, body);
      !s.ok()) {
    return ToGrpcStatus(s);
  }
  for (const auto& [key, value] : output->quality) (*result->mutable_quality())[key] = value;
  return grpc::Status::OK;
}

}  // namespace tryon::server

#pragma once
// JobExecutor: what a worker does with a Job. It decodes the Draco inputs (a timed "decode"
// stage), hands plain meshes to the core job, encodes the results ("encode"), and turns every
// stage report into a JobEvent, a log line and a metric. No geometry happens here.

#include <memory>
#include <vector>

#include "core/jobs/fit_job.h"
#include "core/jobs/transfer_job.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/tri_mesh.h"
#include "core/mesh/validate.h"
#include "core/util/lru_cache.h"
#include "server/body_models.h"
#include "server/job.h"
#include "server/metrics.h"
#include "server/request_meshes.h"

namespace tryon::server {

class JobExecutor {
 public:
  JobExecutor(mesh::MeshLimits limits, Metrics& metrics, DecodedMeshCache& decoded_cache,
              jobs::PreparedTargetCache& solver_cache,
              jobs::CorrespondenceCache& correspondence_cache,
              jobs::RelaxationCache& relaxation_cache, BodyModels& body_models)
      : limits_(limits),
        metrics_(metrics),
        decoded_cache_(decoded_cache),
        solver_cache_(solver_cache),
        correspondence_cache_(correspondence_cache),
        relaxation_cache_(relaxation_cache),
        body_models_(body_models) {}

  // Runs the job to its end: the job is finished (succeeded, failed or cancelled) on return.
  void Execute(const std::shared_ptr<Job>& job);

 private:
  grpc::Status RunTransfer(Job& job, jobs::StageRunner& runner, v1::JobResult* result);
  grpc::Status RunAdaptBody(Job& job, jobs::StageRunner& runner, v1::JobResult* result);
  grpc::Status RunFit(Job& job, jobs::StageRunner& runner, v1::JobResult* result);
  // The "encode" stage: every result mesh to Draco (side by side), appended to `result`.
  // `prepared`: the first result's Draco layout made ahead (may be null; used when it matches).
  // `beside`: with MESH_FORMAT_GLB, a mesh each .glb shows beside its result (the fit's body).
  absl::Status EncodeResults(const std::vector<mesh::TriMesh>& meshes, const Job& job,
                             jobs::StageRunner& runner, v1::JobResult* result,
                             mesh::DracoResultEncoder* prepared = nullptr,
                             const mesh::TriMesh* beside = nullptr);

  const mesh::MeshLimits limits_;
  Metrics& metrics_;
  DecodedMeshCache& decoded_cache_;
  jobs::PreparedTargetCache& solver_cache_;
  jobs::CorrespondenceCache& correspondence_cache_;
  jobs::RelaxationCache& relaxation_cache_;
  BodyModels& body_models_;
};

}  // namespace tryon::server

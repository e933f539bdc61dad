#include "core/jobs/adapt_body_job.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/body/bvh.h"
#include "core/body/skinning.h"
#include "core/status_macros.h"

namespace tryon::jobs {
namespace {

absl::StatusOr<body::Pose> ResolvePose(const BodyPoseRequest& request,
                                       const body::Skeleton& skeleton, StageStats& stats) {
  switch (request.kind) {
    case BodyPoseRequest::Kind::kRest:
      return body::Pose::Rest(skeleton);
    case BodyPoseRequest::Kind::kBvhFrame: {
      ASSIGN_OR_RETURN(body::Bvh bvh, body::ParseBvh(request.bvh_text, "pose"));
      ASSIGN_OR_RETURN(body::BvhPoseResult posed,
                       body::PoseFromBvhFrame(bvh, request.frame, skeleton));
      stats.Set("bvh_matched_joints", posed.matched_joints);
      stats.Set("bvh_ignored_joints", posed.ignored_joints);
      return posed.pose;
    }
    case BodyPoseRequest::Kind::kBoneRotations: {
      body::Pose pose = body::Pose::Rest(skeleton);
      for (const auto& [name, rotation] : request.rotations) {
        const int bone = skeleton.FindBone(name);
        if (bone < 0) {
          return absl::InvalidArgumentError(
              absl::StrCat("pose names bone '", name, "', which the template's skeleton lacks"));
        }
        pose.rotations[bone] = rotation;
      }
      return pose;
    }
  }
  return absl::InternalError("unknown pose kind");
}

}  // namespace

absl::StatusOr<AdaptBodyJobOutput> RunAdaptBodyJob(const AdaptBodyJobInput& input,
                                                   const body::BodyAdapter& adapter,
                                                   const body::MeasurementPredictor* predictor,
                                                   StageRunner& runner) {
  const std::vector<std::string> accepted = adapter.AcceptedNames();
  AdaptBodyJobOutput output;
  body::MeasurementMap targets;

  RETURN_IF_ERROR(runner.Run("predict", [&](StageStats& stats) -> absl::Status {
    if (predictor == nullptr) {
      const bool complete = std::all_of(accepted.begin(), accepted.end(), [&](const auto& name) {
        return input.measurements.count(name) != 0;
      });
      if (!complete) {
        return absl::FailedPreconditionError(
            "the server has no anthropometric survey to predict missing measurements: start it "
            "with --ansur-dir (the ANSUR II CSVs), or give every measurement: " +
            absl::StrJoin(accepted, ", "));
      }
      for (const auto& [name, value] : input.measurements) {
        output.table.push_back({name, value, true, 0, std::nullopt, std::nullopt});
      }
    } else {
      ASSIGN_OR_RETURN(body::Prediction prediction,
                       predictor->Predict(input.measurements, input.gender));
      for (const body::PredictedMeasurement& m : prediction.measurements) {
        output.table.push_back({m.name, m.value, m.source == body::MeasurementSource::kGiven,
                                m.stddev, std::nullopt, std::nullopt});
      }
      stats.Set("given", static_cast<double>(input.measurements.size()));
      stats.Set("predicted",
                static_cast<double>(prediction.measurements.size() - input.measurements.size()));
    }
    for (const MeasurementRow& row : output.table) {
      if (std::find(accepted.begin(), accepted.end(), row.name) != accepted.end()) {
        targets[row.name] = row.value;
      }
    }
    stats.Set("targets", static_cast<double>(targets.size()));
    return absl::OkStatus();
  }));

  body::AdaptedBody adapted;
  RETURN_IF_ERROR(runner.Run("adapt", [&](StageStats& stats) -> absl::Status {
    ASSIGN_OR_RETURN(adapted, adapter.Adapt(targets, runner.cancel()));
    output.warnings = adapted.warnings;
    double worst = 0;
    for (MeasurementRow& row : output.table) {
      if (auto at = adapted.girth_heights.find(row.name); at != adapted.girth_heights.end()) {
        row.measured_at_height = at->second;
      }
      if (auto it = adapted.measured.find(row.name); it != adapted.measured.end()) {
        row.measured = it->second;
        if (targets.count(row.name) != 0) {
          worst = std::max(worst, std::abs(it->second - row.value));
        }
      }
    }
    // The body's own measurements that no survey row carries, so the table lists all it has.
    for (const auto& [name, value] : adapted.measured) {
      const bool listed = std::any_of(output.table.begin(), output.table.end(),
                                      [&](const MeasurementRow& row) { return row.name == name; });
      if (listed) continue;
      MeasurementRow row{name, value, false, 0, value, std::nullopt};
      row.in_survey = false;
      if (auto at = adapted.girth_heights.find(name); at != adapted.girth_heights.end()) {
        row.measured_at_height = at->second;
      }
      output.table.push_back(std::move(row));
    }
    stats.Set("iterations", adapted.iterations);
    stats.Set("max_abs_error_mm", worst);
    output.quality.emplace_back("max_measurement_error_mm", worst);
    output.quality.emplace_back("iterations", adapted.iterations);
    return absl::OkStatus();
  }));

  if (!input.silhouette.empty()) {
    RETURN_IF_ERROR(runner.Run("contour_refinement", [&](StageStats& stats) -> absl::Status {
      ASSIGN_OR_RETURN(body::RefinedBody refined,
                       adapter.RefineContours(adapted, input.silhouette, runner.cancel()));
      // The table reports the refined body: the girths follow the silhouette's sections.
      double worst = 0, drift = 0;
      for (MeasurementRow& row : output.table) {
        auto it = refined.body.measured.find(row.name);
        if (it == refined.body.measured.end()) continue;
        if (row.measured) drift = std::max(drift, std::abs(it->second - *row.measured));
        row.measured = it->second;
        if (!row.in_survey) row.value = it->second;  // the body's own: what it measures
        if (targets.count(row.name) != 0) {
          worst = std::max(worst, std::abs(it->second - row.value));
        }
      }
      const body::ContourRefinement& c = refined.contour;
      stats.Set("levels", static_cast<double>(c.target.size()));
      stats.Set("iterations", c.iterations);
      stats.Set("max_width_error_before_mm", c.max_error_before);
      stats.Set("max_width_error_mm", c.max_error_after);
      stats.Set("max_measurement_change_mm", drift);
      output.quality.emplace_back("silhouette_max_error_before_mm", c.max_error_before);
      output.quality.emplace_back("silhouette_max_error_mm", c.max_error_after);
      output.quality.emplace_back("silhouette_rms_error_before_mm", c.rms_error_before);
      output.quality.emplace_back("silhouette_rms_error_mm", c.rms_error_after);
      output.quality.emplace_back("contour_iterations", c.iterations);
      output.quality.emplace_back("contour_max_measurement_change_mm", drift);
      output.quality.emplace_back("contour_max_measurement_error_mm", worst);
      output.silhouette_target = c.target;
      output.silhouette_before = c.before;
      output.silhouette_after = c.after;
      adapted = std::move(refined.body);
      return absl::OkStatus();
    }));
  }

  RETURN_IF_ERROR(runner.Run("pose", [&](StageStats& stats) -> absl::Status {
    // The adapter already carried the skeleton (its binding is prepared once per template).
    body::BodyTemplate body = adapter.body_template();
    body.mesh.positions = adapted.positions;
    body.mesh.normals.resize(0, 3);
    body.skeleton = adapted.skeleton;
    ASSIGN_OR_RETURN(body::Pose pose, ResolvePose(input.pose, body.skeleton, stats));
    ASSIGN_OR_RETURN(body::BoneTransforms transforms,
                     body::ComputeBoneTransforms(body.skeleton, pose));
    ASSIGN_OR_RETURN(body.mesh.positions,
                     body::SkinPositions(body.mesh.positions, body.weights, transforms));
    body.skeleton = body::PoseSkeleton(body.skeleton, transforms);
    body.mesh.name = "body";
    body.mesh.metadata["units"] = "mm";
    stats.Set("vertices", body.mesh.num_vertices());
    stats.Set("posed", input.pose.kind == BodyPoseRequest::Kind::kRest ? 0 : 1);
    output.body = std::move(body);
    return absl::OkStatus();
  }));
  return output;
}

}  // namespace tryon::jobs

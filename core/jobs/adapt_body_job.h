#pragma once
// The `adapt_body` job without RPC: predict the measurements the customer did not give (ANSUR II),
// deform the template to the full set, refine it to the customer's silhouette when one is given
// (contour_refinement.h), and pose the result by linear blend skinning.

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "absl/status/statusor.h"
#include "core/body/body_adaptation.h"
#include "core/body/makehuman_template.h"
#include "core/body/measurement_predictor.h"
#include "core/jobs/stage_runner.h"

namespace tryon::jobs {

struct BodyPoseRequest {
  enum class Kind { kRest, kBvhFrame, kBoneRotations } kind = Kind::kRest;
  std::string bvh_text;  // kBvhFrame
  int frame = 0;
  std::map<std::string, Eigen::Quaterniond> rotations;  // kBoneRotations, by bone name
};

struct AdaptBodyJobInput {
  std::string gender;
  body::MeasurementMap measurements;  // given: ANSUR II name -> mm (weightkg: kg)
  BodyPoseRequest pose;
  // Optional silhouette widths (§3.4): when given, the adapted body is refined to them in the
  // stage "contour_refinement" (before posing).
  std::vector<body::SilhouetteLevel> silhouette;
};

struct MeasurementRow {
  std::string name;
  double value = 0;  // given or predicted
  bool given = false;
  double stddev = 0;
  std::optional<double> measured;  // on the result, for the measurements the adaptation controls
  std::optional<double> measured_at_height;  // girths: where on the result (mm above the floor)
  // false for tryon's own measurements that the survey lacks (the underbust girth, the derived
  // thigh and calf lengths): measured on the body only, `value` is what it measures.
  bool in_survey = true;
};

struct AdaptBodyJobOutput {
  body::BodyTemplate body;  // adapted (and posed): mesh, skeleton, weights
  std::vector<MeasurementRow> table;
  std::vector<std::pair<std::string, double>> quality;
  std::vector<std::string> warnings;  // for the user (see body::AdaptedBody::warnings)
  // With a silhouette: its levels (heights resolved) and the widths before and after refinement.
  std::vector<body::SilhouetteWidth> silhouette_target, silhouette_before, silhouette_after;
};

// `predictor` may be null only when every measurement the adapter accepts is given.
absl::StatusOr<AdaptBodyJobOutput> RunAdaptBodyJob(const AdaptBodyJobInput& input,
                                                   const body::BodyAdapter& adapter,
                                                   const body::MeasurementPredictor* predictor,
                                                   StageRunner& runner);

}  // namespace tryon::jobs

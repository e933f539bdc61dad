#pragma once
// BodyModels: what the body jobs need, loaded once at start-up: the ANSUR II survey's predictors
// (for Predict and adapt_body) and the body templates of --templates, each with its adapter
// (the per-template precomputation and factorization), prepared on first use and kept.

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/body/body_adaptation.h"
#include "core/body/makehuman_template.h"
#include "core/body/measurement_predictor.h"
#include "core/util/cancel_token.h"

namespace tryon::server {

class BodyModels {
 public:
  // Loads once, before the server takes requests. Either directory may be empty (that
  // capability is then unavailable). A directory given but unreadable, or a bad file in it, is an
  // error: better to refuse to start than to serve half.
  absl::Status Load(const std::string& ansur_dir, const std::string& templates_dir);

  // "" or "gaussian": the conditional Gaussian (default); "svd": the paper's method. nullptr
  // without a survey; INVALID_ARGUMENT for an unknown method.
  absl::StatusOr<const body::MeasurementPredictor*> Predictor(const std::string& method) const;
  bool has_survey() const { return gaussian_ != nullptr; }

  // The adapter of template `name` (file name, with or without .drc; "" = the first by name).
  // FAILED_PRECONDITION without templates, NOT_FOUND for an unknown name. *prepared_now tells
  // whether this call paid for the preparation.
  absl::StatusOr<std::shared_ptr<const body::BodyAdapter>> Adapter(const std::string& name,
                                                                   const util::CancelToken& cancel,
                                                                   bool* prepared_now);
  std::vector<std::string> template_names() const;
  // OK when Adapter(name) can find the template; its FAILED_PRECONDITION / NOT_FOUND otherwise.
  // Cheap: admission calls it so a job that cannot run is refused at once.
  absl::Status CheckTemplate(const std::string& name) const;

 private:
  struct Template;
  // The entry for `name` ("" = the first), or the error Adapter reports.
  absl::StatusOr<Template*> Find(const std::string& name) const;

  struct Template {
    body::BodyTemplate body;
    std::mutex mu;  // guards adapter: one preparation, however many jobs ask at once
    std::shared_ptr<const body::BodyAdapter> adapter;
  };

  std::unique_ptr<body::MeasurementPredictor> gaussian_;
  std::unique_ptr<body::MeasurementPredictor> svd_;
  std::map<std::string, std::unique_ptr<Template>> templates_;  // by name, sorted
};

}  // namespace tryon::server

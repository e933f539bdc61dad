#include "server/body_models.h"

#include <filesystem>

#include <spdlog/spdlog.h>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/body/anthropometric_survey.h"
#include "core/body/template_file.h"
#include "core/status_macros.h"

namespace tryon::server {

absl::Status BodyModels::Load(const std::string& ansur_dir, const std::string& templates_dir) {
  BodyModels* models = this;
  if (!ansur_dir.empty()) {
    ASSIGN_OR_RETURN(body::AnthropometricSurvey survey, body::LoadAnsur(ansur_dir));
    ASSIGN_OR_RETURN(models->gaussian_, body::ConditionalGaussianPredictor::Fit(survey));
    ASSIGN_OR_RETURN(models->svd_, body::CorrelationSvdPredictor::Fit(survey));
    spdlog::info("anthropometric survey loaded from {}", ansur_dir);
  }
  if (!templates_dir.empty()) {
    std::error_code ec;
    std::vector<std::filesystem::path> files;
    for (const auto& entry : std::filesystem::directory_iterator(templates_dir, ec)) {
      if (entry.is_regular_file() && absl::EndsWithIgnoreCase(entry.path().string(), ".drc")) {
        files.push_back(entry.path());
      }
    }
    if (ec) {
      return absl::NotFoundError(
          absl::StrCat("--templates ", templates_dir, ": cannot read the directory"));
    }
    for (const auto& path : files) {
      ASSIGN_OR_RETURN(body::BodyTemplate body, body::ReadTemplateFile(path.string()));
      auto entry = std::make_unique<Template>();
      entry->body = std::move(body);
      spdlog::info("template {} loaded ({} vertices, {} bones)", path.stem().string(),
                   entry->body.mesh.num_vertices(), entry->body.skeleton.num_bones());
      models->templates_[path.stem().string()] = std::move(entry);
    }
    if (models->templates_.empty()) {
      spdlog::warn("--templates {} holds no .drc template; adapt_body will be refused",
                   templates_dir);
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<const body::MeasurementPredictor*> BodyModels::Predictor(
    const std::string& method) const {
  if (method.empty() || method == "gaussian") return gaussian_.get();
  if (method == "svd") return svd_.get();
  return absl::InvalidArgumentError(
      absl::StrCat("prediction method '", method, "' is not gaussian or svd"));
}

absl::StatusOr<BodyModels::Template*> BodyModels::Find(const std::string& requested) const {
  if (templates_.empty()) {
    return absl::FailedPreconditionError(
        "the server has no body template: import one with `tryon template import-makehuman "
        "MAKEHUMAN_DIR -o DIR/makehuman.drc` and start tryon-server with --templates DIR");
  }
  std::string name = requested;
  if (absl::EndsWithIgnoreCase(name, ".drc")) name.resize(name.size() - 4);
  auto it = name.empty() ? templates_.begin() : templates_.find(name);
  if (it == templates_.end()) {
    return absl::NotFoundError(absl::StrCat("template '", requested,
                                            "' is unknown; the server has ",
                                            absl::StrJoin(template_names(), ", ")));
  }
  return it->second.get();
}

absl::Status BodyModels::CheckTemplate(const std::string& name) const {
  return Find(name).status();
}

absl::StatusOr<std::shared_ptr<const body::BodyAdapter>> BodyModels::Adapter(
    const std::string& requested, const util::CancelToken& cancel, bool* prepared_now) {
  *prepared_now = false;
  ASSIGN_OR_RETURN(Template * found, Find(requested));
  Template& entry = *found;
  std::lock_guard<std::mutex> lock(entry.mu);
  if (entry.adapter == nullptr) {
    ASSIGN_OR_RETURN(entry.adapter, body::BodyAdapter::Prepare(entry.body, {}, cancel));
    *prepared_now = true;
  }
  return entry.adapter;
}

std::vector<std::string> BodyModels::template_names() const {
  std::vector<std::string> names;
  for (const auto& [name, entry] : templates_) names.push_back(name);
  return names;
}

}  // namespace tryon::server

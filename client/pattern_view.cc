#include "client/pattern_view.h"

#include <cstdio>

#include "client/mesh_files.h"
#include "core/jobs/correspondence_stages.h"
#include "core/pattern/correspondence_obj.h"
#include "core/pattern/pattern_correspondence.h"
#include "core/status_macros.h"

namespace tryon::client {
namespace {

absl::StatusOr<pattern::Pattern> PatternOf(const mesh::TriMesh& garment,
                                           const std::string& pattern_file) {
  if (pattern_file.empty()) return pattern::PatternFromUvCharts(garment);
  ASSIGN_OR_RETURN(mesh::TriMesh sent, LoadMesh(pattern_file));
  ASSIGN_OR_RETURN(pattern::Pattern p, pattern::PatternFromMeshes({sent}, pattern_file));
  RETURN_IF_ERROR(
      pattern::MapPatternToGarment(garment, jobs::PatternUvTolerance(p, /*requested=*/0), &p));
  return p;
}

}  // namespace

absl::Status WritePatternView(const mesh::TriMesh& source, const mesh::TriMesh& target,
                              const std::string& source_pattern, const std::string& target_pattern,
                              const pattern::PairingOptions& pairing, const std::string& path) {
  ASSIGN_OR_RETURN(pattern::Pattern s, PatternOf(source, source_pattern));
  ASSIGN_OR_RETURN(pattern::Pattern t, PatternOf(target, target_pattern));
  pattern::PatternCorrespondenceOptions options;
  options.pairing = pairing;
  options.max_threads = 2;
  ASSIGN_OR_RETURN(pattern::PatternCorrespondence pc,
                   pattern::ComputePatternCorrespondence(s, t, options));
  RETURN_IF_ERROR(pattern::WritePatternCorrespondenceObj(pc, path));
  std::fprintf(stderr, "pattern view: %zu panel pairs, %zu markers -> %s\n", pc.panels.size(),
               pc.markers.size(), path.c_str());
  return absl::OkStatus();
}

}  // namespace tryon::client

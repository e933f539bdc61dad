// The fuzz build links client/job_args.cc (for its --silhouette parser) without
// client/pattern_view.cc, whose pattern correspondence pulls in most of core/ (CGAL, minutes per
// file under ASan). Only `tryon run transfer --pattern-view` calls it; no fuzz target does.
#include <cstdlib>

#include "client/pattern_view.h"

namespace tryon::client {

absl::Status WritePatternView(const mesh::TriMesh&, const mesh::TriMesh&, const std::string&,
                              const std::string&, const pattern::PairingOptions&,
                              const std::string&) {
  std::abort();  // unreachable in the fuzz targets
}

}  // namespace tryon::client

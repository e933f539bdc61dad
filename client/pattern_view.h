#pragma once
// `tryon run transfer --pattern-view FILE.obj`: the sewing-pattern correspondence of the two
// garments drawn as an OBJ a person can open (both patterns side by side, lines between matched
// vertices and corners). It is computed on the client with the same core code and options the
// server uses, from the same files, so what it shows is what the job's markers come from.

#include <string>

#include "absl/status/status.h"
#include "core/mesh/tri_mesh.h"
#include "core/pattern/panel_pairing.h"

namespace tryon::client {

// `source_pattern` / `target_pattern`: pattern files, or "" for the garments' UV charts.
absl::Status WritePatternView(const mesh::TriMesh& source, const mesh::TriMesh& target,
                              const std::string& source_pattern, const std::string& target_pattern,
                              const pattern::PairingOptions& pairing, const std::string& path);

}  // namespace tryon::client

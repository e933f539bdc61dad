#pragma once
// `tryon run transfer --correspondence-view FILE.obj`: the correspondence the job computed and
// used (JobResult.correspondence, asked with TransferJob.correspondence_view), drawn as an OBJ a
// person can open in any mesh viewer: the target (group `target`, when it was sent as a file),
// the source reference laid onto it by the non-rigid ICP (group `deformed_source`), and every
// `pair_stride`-th triangle pair as a line between the two triangles' centroids (group `pairs`).
// Where the deformed source crumples, folds over or leaves the target bare, the correspondence
// is wrong there; long pair lines show triangles paired across the garment.

#include <string>

#include "absl/status/status.h"
#include "core/mesh/tri_mesh.h"
#include "tryon/v1/tryon.pb.h"

namespace tryon::client {

// `target` may be null (sent as an asset): then only the deformed source is written.
// INVALID_ARGUMENT when the view is empty or its Draco does not decode, or a pair's face is out
// of range; NOT_FOUND / PERMISSION_DENIED when the file cannot be written.
absl::Status WriteCorrespondenceView(const v1::CorrespondenceView& view,
                                     const mesh::TriMesh* target, const std::string& path,
                                     int pair_stride = 10);

}  // namespace tryon::client

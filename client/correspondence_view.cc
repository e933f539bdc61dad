#include "client/correspondence_view.h"

#include <fstream>

#include "absl/strings/str_cat.h"
#include "core/geometry/mesh_normals.h"
#include "core/mesh/draco_codec.h"

namespace tryon::client {
namespace {

// Vertices and faces of `m` as OBJ group `name`; `base` is the number of vertices written before.
void WriteMesh(std::ostream& out, const mesh::TriMesh& m, const char* name, int base) {
  out << "o " << name << "\n";
  for (int v = 0; v < m.num_vertices(); ++v) {
    out << "v " << m.positions(v, 0) << " " << m.positions(v, 1) << " " << m.positions(v, 2)
        << "\n";
  }
  for (int f = 0; f < m.num_faces(); ++f) {
    out << "f " << base + m.faces(f, 0) + 1 << " " << base + m.faces(f, 1) + 1 << " "
        << base + m.faces(f, 2) + 1 << "\n";
  }
}

}  // namespace

absl::Status WriteCorrespondenceView(const v1::CorrespondenceView& view,
                                     const mesh::TriMesh* target, const std::string& path,
                                     int pair_stride) {
  if (view.deformed_source().draco().empty()) {
    return absl::InvalidArgumentError(
        "the result carries no correspondence (the same-topology mode has none: vertex i is "
        "vertex i)");
  }
  auto deformed = mesh::DecodeDraco(view.deformed_source().draco(), "deformed_source");
  if (!deformed.ok()) return deformed.status();
  if (view.source_faces_size() != view.target_faces_size()) {
    return absl::InvalidArgumentError("the correspondence's pair lists differ in length");
  }
  std::ofstream out(path);
  if (!out) return absl::PermissionDeniedError(absl::StrCat("cannot write '", path, "'"));
  out.precision(9);
  out << "# tryon correspondence view: the target, the source reference laid onto it by the\n"
         "# job's non-rigid ICP, and every "
      << pair_stride << "-th of " << view.source_faces_size()
      << " triangle pairs as a line between centroids\n";
  int base = 0;
  if (target != nullptr) {
    WriteMesh(out, *target, "target", base);
    base += target->num_vertices();
  }
  WriteMesh(out, *deformed, "deformed_source", base);
  base += deformed->num_vertices();
  if (target != nullptr) {
    out << "o pairs\n";
    const mesh::Positions from = geometry::FaceCentroids(deformed->positions, deformed->faces);
    const mesh::Positions to = geometry::FaceCentroids(target->positions, target->faces);
    int lines = 0;
    for (int i = 0; i < view.source_faces_size(); i += pair_stride) {
      const int s = view.source_faces(i), t = view.target_faces(i);
      if (s < 0 || s >= deformed->num_faces() || t < 0 || t >= target->num_faces()) {
        return absl::InvalidArgumentError(
            absl::StrCat("triangle pair ", i, " (", s, ", ", t, ") is out of range"));
      }
      const Eigen::RowVector3d a = from.row(s), b = to.row(t);
      out << "v " << a.x() << " " << a.y() << " " << a.z() << "\n"
          << "v " << b.x() << " " << b.y() << " " << b.z() << "\n"
          << "l " << base + 2 * lines + 1 << " " << base + 2 * lines + 2 << "\n";
      ++lines;
    }
  }
  out.close();
  if (!out) return absl::InternalError(absl::StrCat("writing '", path, "' failed"));
  return absl::OkStatus();
}

}  // namespace tryon::client

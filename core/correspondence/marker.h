#pragma once
// A correspondence marker: a vertex of the source reference mesh and the target vertex it must
// land on. Markers come from a user's list (marker-driven transfer) or from the sewing-pattern
// correspondence of two garments, and seed the non-rigid ICP.

namespace tryon::correspondence {

struct Marker {
  int source = -1;  // vertex index in the source reference mesh
  int target = -1;  // vertex index in the target mesh

  friend bool operator==(const Marker&, const Marker&) = default;
};

}  // namespace tryon::correspondence

#pragma once
// The demo's own sample data: a sleeve-like tube (the source) in its reference shape and bent at
// the elbow with wrinkles on the inside of the bend, and a larger size of the same tube (the
// target, same topology). Made here so the demo needs no files.

#include "core/mesh/tri_mesh.h"

namespace tryon::client {

struct DemoMeshes {
  mesh::TriMesh source_reference;
  mesh::TriMesh source_deformed;
  mesh::TriMesh target;
  // The target bent by the same elbow bend, without wrinkles: what a person expects to see.
  mesh::TriMesh target_bent;
  // The same larger size meshed differently (another topology: 3/4 of the resolution), with its
  // front/back panels and UVs, for the pattern mode; and it bent by the elbow bend.
  mesh::TriMesh other_target;
  mesh::TriMesh other_target_bent;
};

// Millimetres: a 600 mm sleeve of radius 55 mm (source) and 66 mm x 660 mm (target).
DemoMeshes MakeDemoMeshes(int around = 48, int along = 96);

}  // namespace tryon::client

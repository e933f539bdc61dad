#pragma once
// Real data for the benchmarks, from ../shared/data (TRYON_DATA_DIR): loaded on demand, nullptr
// when missing (the benchmark then skips with a message).

#include <memory>
#include <string>

#include "core/mesh/obj_io.h"
#include "core/mesh/tri_mesh.h"
#include "core/pattern/vertex_labels.h"

namespace tryon::bench {

// A Korosteleva 2021 tee (centimetres; UVs = pattern cm) with its panel labels as face labels.
inline std::unique_ptr<mesh::TriMesh> LoadTee(const std::string& id) {
  const std::string base =
      std::string(TRYON_DATA_DIR) + "/garments/korosteleva2021_tees/" + id + "/" + id;
  auto mesh = mesh::ReadObj(base + "_sim.obj");
  auto labels = pattern::ReadVertexLabels(base + "_sim_segmentation.txt");
  if (!mesh.ok() || !labels.ok()) return nullptr;
  if (!pattern::ApplyVertexLabels(*labels, &*mesh).ok()) return nullptr;
  mesh->name = id;
  return std::make_unique<mesh::TriMesh>(*std::move(mesh));
}

inline constexpr char kTeeA[] = "tee_0ADQ2LDQJA";
inline constexpr char kTeeB[] = "tee_0AZKWACRSY";

}  // namespace tryon::bench

#pragma once
// Real data for the benchmarks, from ../shared/data (TRYON_DATA_DIR): loaded on demand, nullptr
// when missing (the benchmark then skips with a message).

#include <cmath>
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

// The synthetic pose of the transfer benchmarks: bends a mesh of extent ~800 round a circle of
// radius 900 about Z and twists it about X: smooth, large, and different for every triangle.
inline mesh::Positions BendAndTwist(const mesh::Positions& p) {
  mesh::Positions out(p.rows(), 3);
  const double radius = 900.0;
  for (Eigen::Index v = 0; v < p.rows(); ++v) {
    const double x = p(v, 0), y = p(v, 1), z = p(v, 2);
    const double twist = 0.002 * x;
    const double yt = y * std::cos(twist) - z * std::sin(twist);
    const double zt = y * std::sin(twist) + z * std::cos(twist);
    const double angle = x / radius;
    out.row(v) << (radius + yt) * std::sin(angle), (radius + yt) * std::cos(angle) - radius, zt;
  }
  return out;
}

inline constexpr char kTeeA[] = "tee_0ADQ2LDQJA";
inline constexpr char kTeeB[] = "tee_0AZKWACRSY";

}  // namespace tryon::bench

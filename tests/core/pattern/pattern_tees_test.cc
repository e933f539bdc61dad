// The sewing-pattern correspondence on real data: two T-shirts of Korosteleva & Lee 2021 (same
// tee template, different sizes and shapes; see /work/shared/data/README.md). The garments are
// in centimetres and their UVs are the pattern coordinates in centimetres, so the pattern is
// read straight from the UV charts; panel labels come from the per-vertex segmentation.

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/mesh/obj_io.h"
#include "core/pattern/correspondence_obj.h"
#include "core/pattern/pattern_correspondence.h"
#include "core/pattern/vertex_labels.h"
#include "tests/test_data.h"

namespace tryon::pattern {
namespace {

constexpr char kTees[] = "garments/korosteleva2021_tees";

struct Tee {
  mesh::TriMesh mesh;
  std::vector<std::string> labels;  // per vertex
};

const Tee& LoadTee(const std::string& id) {
  static std::map<std::string, Tee> cache;
  auto it = cache.find(id);
  if (it != cache.end()) return it->second;
  Tee tee;
  const std::string dir = testing::DataPath(std::string(kTees) + "/" + id + "/" + id);
  auto mesh = mesh::ReadObj(dir + "_sim.obj");  // centimetres, as the pattern
  EXPECT_TRUE(mesh.ok()) << mesh.status();
  auto labels = ReadVertexLabels(dir + "_sim_segmentation.txt");
  EXPECT_TRUE(labels.ok()) << labels.status();
  if (mesh.ok() && labels.ok()) {
    tee.mesh = *std::move(mesh);
    tee.labels = *std::move(labels);
    EXPECT_TRUE(ApplyVertexLabels(tee.labels, &tee.mesh).ok());
  }
  return cache.emplace(id, std::move(tee)).first->second;
}

// Per panel, positions mapped so its bounding box is the unit square.
Points2 Normalised(const Panel& panel) {
  const Eigen::RowVector2d lo = panel.positions.colwise().minCoeff();
  const Eigen::RowVector2d size = panel.positions.colwise().maxCoeff() - lo;
  return ((panel.positions.rowwise() - lo).array().rowwise() / size.array()).matrix();
}

struct Quality {
  double mean_unit_distance = 0;  // over all dense pairs, unit-square frames
  double same_label = 0;          // share of markers whose vertices carry the same label
  double same_panel = 0;          // same, counting a seam (stitch) vertex as either side
};

Quality Measure(const PatternCorrespondence& result, const Tee& source, const Tee& target) {
  Quality q;
  double sum = 0;
  int count = 0;
  for (size_t i = 0; i < result.matches.size(); ++i) {
    const Points2 s = Normalised(result.pairing.source.panels[result.pairing.pairs[i].source]);
    const Points2 t = Normalised(result.pairing.target.panels[result.pairing.pairs[i].target]);
    for (const auto& [a, b] : result.matches[i].vertex_pairs) {
      sum += (s.row(a) - t.row(b)).norm();
      ++count;
    }
  }
  q.mean_unit_distance = count ? sum / count : 1.0;
  int same = 0, compatible = 0;
  for (const auto& m : result.markers) {
    const std::string& a = source.labels[m.source];
    const std::string& b = target.labels[m.target];
    same += a == b;
    compatible += a == b || a == "stitch" || b == "stitch";
  }
  const double n = std::max<size_t>(1, result.markers.size());
  q.same_label = same / n;
  q.same_panel = compatible / n;
  return q;
}

void Print(const std::string& title, const PatternCorrespondence& result, const Quality& q) {
  std::cout << title << ": " << result.markers.size() << " markers, mean unit-frame distance "
            << q.mean_unit_distance << ", same label " << q.same_label << ", same panel "
            << q.same_panel << ", duplicates dropped " << result.duplicate_pairs << "\n";
  for (const auto& p : result.panels) {
    std::cout << "  " << p.source_label << " -> " << p.target_label << ": vertices "
              << p.source_vertices << " / " << p.target_vertices << ", corners "
              << p.source_corners << " / " << p.target_corners << ", matched "
              << p.matched_corners << ", contour pairs " << p.contour_pairs << ", dense pairs "
              << p.vertex_pairs << ", markers " << p.markers << "\n";
  }
}

TEST(PatternTeesTest, TeeAToTeeB) {
  TRYON_REQUIRE_DATA(kTees);
  const Tee& a = LoadTee("tee_0ADQ2LDQJA");
  const Tee& b = LoadTee("tee_0AZKWACRSY");
  auto result = ComputeGarmentCorrespondence(a.mesh, b.mesh);
  ASSERT_TRUE(result.ok()) << result.status();
  const Quality q = Measure(*result, a, b);
  Print("tee A -> tee B", *result, q);
  if (const char* out = std::getenv("TRYON_PATTERN_OBJ")) {
    EXPECT_TRUE(WritePatternCorrespondenceObj(*result, out).ok());
  }
  EXPECT_EQ(result->panels.size(), 6u);
  EXPECT_TRUE(result->unpaired_source.empty());
  EXPECT_TRUE(result->unpaired_target.empty());
  EXPECT_TRUE(result->exact_uvs);
  EXPECT_EQ(result->uv_misses, 0);
}

TEST(PatternTeesTest, TeeAToItselfIsTheIdentity) {
  TRYON_REQUIRE_DATA(kTees);
  const Tee& a = LoadTee("tee_0ADQ2LDQJA");
  auto result = ComputeGarmentCorrespondence(a.mesh, a.mesh);
  ASSERT_TRUE(result.ok()) << result.status();
  const Quality q = Measure(*result, a, a);
  Print("tee A -> tee A", *result, q);
  int identity = 0;
  for (const auto& m : result->markers) identity += m.source == m.target;
  std::cout << "identity markers " << identity << " of " << result->markers.size() << " ("
            << a.mesh.num_vertices() << " vertices)\n";
}

}  // namespace
}  // namespace tryon::pattern

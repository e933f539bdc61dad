// The sewing-pattern correspondence on real data: two T-shirts of Korosteleva & Lee 2021 (same
// tee template, different sizes and shapes; see /work/shared/data/README.md). The garments are
// in centimetres and their UVs are the pattern coordinates in centimetres, so the pattern is
// read straight from the UV charts; panel labels come from the per-vertex segmentation.

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/mesh/obj_io.h"
#include "core/pattern/correspondence_obj.h"
#include "core/pattern/pattern_correspondence.h"
#include "core/pattern/vertex_labels.h"
#include "tests/test_data.h"

namespace tryon::pattern {
namespace {

constexpr char kTees[] = "garments/korosteleva2021_tees";

// The design (specification.json) frame of one panel. The garment's UVs are the panel's design
// coordinates moved so the first edge starts at the origin and turned so it runs along +u
// (checked on both tees: every specification vertex then lies on a UV vertex, within 1 cm).
// The design frame keeps the template's orientation in every design, the UV frame does not.
struct DesignPanel {
  std::vector<Eigen::Vector2d> vertices;  // in UV coordinates
  Eigen::Vector2d origin;                 // design position of UV (0, 0)
  double angle = 0;                       // UV -> design rotation
  Eigen::Vector2d ToDesign(const Eigen::Vector2d& uv) const {
    return origin + Eigen::Rotation2Dd(angle) * uv;
  }
};

struct Tee {
  mesh::TriMesh mesh;
  std::vector<std::string> labels;  // per vertex
  std::map<std::string, DesignPanel> design;
};

std::map<std::string, DesignPanel> ReadDesign(const std::string& path) {
  std::map<std::string, DesignPanel> out;
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  if (!in) return out;
  const nlohmann::json spec = nlohmann::json::parse(in);
  for (const auto& [name, panel] : spec["pattern"]["panels"].items()) {
    std::vector<Eigen::Vector2d> vertices;
    for (const auto& v : panel["vertices"]) vertices.emplace_back(v[0], v[1]);
    const auto& first = panel["edges"][0]["endpoints"];
    const Eigen::Vector2d a = vertices[first[0].get<int>()], b = vertices[first[1].get<int>()];
    DesignPanel d;
    d.origin = a;
    d.angle = std::atan2(b.y() - a.y(), b.x() - a.x());
    const Eigen::Rotation2Dd to_uv(-d.angle);
    for (const Eigen::Vector2d& v : vertices) d.vertices.push_back(to_uv * (v - a));
    out[name] = d;
  }
  return out;
}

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
  tee.design = ReadDesign(testing::DataPath(std::string(kTees) + "/" + id + "/specification.json"));
  return cache.emplace(id, std::move(tee)).first->second;
}

// Per panel, positions in the design frame, mapped so the bounding box is the unit square; the
// panel's specification vertices in the same frame go to *design_vertices.
Points2 Normalised(const Panel& panel, const DesignPanel& design,
                   std::vector<Eigen::RowVector2d>* design_vertices = nullptr) {
  Points2 p(panel.num_vertices(), 2);
  for (int v = 0; v < panel.num_vertices(); ++v) {
    p.row(v) = design.ToDesign(panel.positions.row(v).transpose()).transpose();
  }
  const Eigen::RowVector2d lo = p.colwise().minCoeff();
  const Eigen::RowVector2d size = p.colwise().maxCoeff() - lo;
  if (design_vertices != nullptr) {
    for (const Eigen::Vector2d& uv : design.vertices) {
      design_vertices->push_back((design.ToDesign(uv).transpose() - lo).array() / size.array());
    }
  }
  return ((p.rowwise() - lo).array().rowwise() / size.array()).matrix();
}

// The specification vertex a UV position sits on (within 1.5 cm: the worst offset measured is
// 0.99 cm, the V-neck tips), or -1.
int DesignVertex(const DesignPanel& design, const Eigen::Vector2d& uv) {
  int best = -1;
  double best_distance = 1.5;
  for (size_t i = 0; i < design.vertices.size(); ++i) {
    const double d = (design.vertices[i] - uv).norm();
    if (d < best_distance) best = static_cast<int>(i), best_distance = d;
  }
  return best;
}

struct Quality {
  double mean_unit_distance = 0;  // over all dense pairs, unit-square design frames
  // The same distance between corresponding specification vertices (the template's corners):
  // how far the two designs differ in these frames where the answer is known exactly.
  double mean_design_vertex_distance = 0;
  int corner_pairs_on_design_vertices = 0;  // matched corner pairs with both ends on one
  int corner_pairs_same_vertex = 0;         // ... on the same specification vertex
  double same_label = 0;                    // share of markers whose vertices carry the same label
  double same_panel = 0;                    // same, counting a seam (stitch) vertex as either side
};

Quality Measure(const PatternCorrespondence& result, const Tee& source, const Tee& target) {
  Quality q;
  double sum = 0;
  int count = 0, design_vertices = 0;
  for (size_t i = 0; i < result.matches.size(); ++i) {
    const Panel& sp = result.pairing.source.panels[result.pairing.pairs[i].source];
    const Panel& tp = result.pairing.target.panels[result.pairing.pairs[i].target];
    if (!source.design.count(sp.label) || !target.design.count(tp.label)) continue;
    const DesignPanel& sd = source.design.at(sp.label);
    const DesignPanel& td = target.design.at(tp.label);
    std::vector<Eigen::RowVector2d> s_corners, t_corners;
    const Points2 s = Normalised(sp, sd, &s_corners);
    const Points2 t = Normalised(tp, td, &t_corners);
    for (size_t k = 0; k < s_corners.size() && k < t_corners.size(); ++k) {
      q.mean_design_vertex_distance += (s_corners[k] - t_corners[k]).norm();
      ++design_vertices;
    }
    for (const auto& [a, b] : result.matches[i].vertex_pairs) {
      sum += (s.row(a) - t.row(b)).norm();
      ++count;
    }
    for (const auto& [a, b] : result.matches[i].corner_pairs) {
      const int da = DesignVertex(sd, sp.positions.row(a).transpose());
      const int db = DesignVertex(td, tp.positions.row(b).transpose());
      if (da < 0 || db < 0) continue;
      ++q.corner_pairs_on_design_vertices;
      q.corner_pairs_same_vertex += da == db;
    }
  }
  q.mean_unit_distance = count ? sum / count : 1.0;
  q.mean_design_vertex_distance /= std::max(1, design_vertices);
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

void ExpectOneToOne(const PatternCorrespondence& result) {
  std::set<int> sources, targets;
  for (const auto& m : result.markers) {
    EXPECT_TRUE(sources.insert(m.source).second) << "source vertex " << m.source << " twice";
    EXPECT_TRUE(targets.insert(m.target).second) << "target vertex " << m.target << " twice";
  }
}

void Print(const std::string& title, const PatternCorrespondence& result, const Quality& q) {
  std::cout << title << ": " << result.markers.size() << " markers, mean unit-frame distance "
            << q.mean_unit_distance << " (design vertices " << q.mean_design_vertex_distance
            << "), same label " << q.same_label << ", same panel " << q.same_panel
            << ", duplicates dropped " << result.duplicate_pairs
            << ", corner pairs on the same design vertex " << q.corner_pairs_same_vertex << " of "
            << q.corner_pairs_on_design_vertices << "\n";
  for (const auto& p : result.panels) {
    std::cout << "  " << p.source_label << " -> " << p.target_label << ": vertices "
              << p.source_vertices << " / " << p.target_vertices << ", rotation "
              << p.rotation_degrees << " deg, corners " << p.source_corners << " / "
              << p.target_corners << ", matched " << p.matched_corners << ", contour pairs "
              << p.contour_pairs << ", dense pairs " << p.vertex_pairs << ", markers " << p.markers
              << "\n";
  }
}

// Per garment vertex, its v coordinate in the normalised UV bounding box of its panel (by
// label; -1 for seam vertices, which belong to two panels): the frame a PanelSplit cuts in.
std::vector<double> HalfHeights(const Tee& tee) {
  const mesh::TriMesh& m = tee.mesh;
  std::vector<double> v(m.num_vertices(), -1.0);
  for (int f = 0; f < m.faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) v[m.faces(f, k)] = m.uvs(m.uv_faces(f, k), 1);
  }
  std::map<std::string, std::pair<double, double>> range;
  for (int i = 0; i < m.num_vertices(); ++i) {
    auto [it, fresh] = range.emplace(tee.labels[i], std::make_pair(v[i], v[i]));
    it->second.first = std::min(it->second.first, v[i]);
    it->second.second = std::max(it->second.second, v[i]);
  }
  for (int i = 0; i < m.num_vertices(); ++i) {
    const auto [lo, hi] = range.at(tee.labels[i]);
    v[i] = tee.labels[i] == "stitch" || hi <= lo ? -1.0 : (v[i] - lo) / (hi - lo);
  }
  return v;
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
  // Every panel paired, every pattern vertex has its garment vertex (exact UV wedges).
  EXPECT_EQ(result->panels.size(), 6u);
  EXPECT_TRUE(result->unpaired_source.empty());
  EXPECT_TRUE(result->unpaired_target.empty());
  EXPECT_TRUE(result->exact_uvs);
  EXPECT_EQ(result->uv_misses, 0);
  EXPECT_EQ(result->unmapped_pairs, 0);
  ExpectOneToOne(*result);
  // Mutually closest pairs between meshes of different density number at most the coarser
  // panel's vertices; 81-88% of them are paired here (measured). Half would mean large parts of
  // a panel left unpaired, i.e. a failed alignment.
  for (const auto& p : result->panels) {
    EXPECT_GE(p.markers, 0.5 * std::min(p.source_vertices, p.target_vertices)) << p.source_label;
  }
  // Matched corners land on corresponding corners: every matched pair whose ends sit on
  // specification vertices sits on the same one (measured 24 of 24; 33 and 28 such corners are
  // found on A and B, the rest have no partner close enough to be mutual best).
  EXPECT_GE(q.corner_pairs_on_design_vertices, 20);
  EXPECT_EQ(q.corner_pairs_same_vertex, q.corner_pairs_on_design_vertices);
  // Pairs stay in the same part of their panels: mean distance 0.055 of the panel size in the
  // unit-square design frames (measured). The two designs themselves move corresponding
  // specification corners by 0.17 on average in these frames, and a panel paired upside down or
  // mirrored gives ~0.5, so 0.1 separates "same region" from "wrong region".
  EXPECT_LT(q.mean_unit_distance, 0.1);
  // Semantics in 3D: 99.6% of the markers join vertices of the same segmentation label
  // (measured), the rest join a seam (`stitch`) vertex to a vertex next to the seam; counting a
  // seam vertex as belonging to either side, all are on the same panel.
  EXPECT_GE(q.same_label, 0.99);
  EXPECT_GE(q.same_panel, 0.999);
}

TEST(PatternTeesTest, MergedSleevesStillPairFrontWithFrontAndBackWithBack) {
  TRYON_REQUIRE_DATA(kTees);
  const Tee& a = LoadTee("tee_0ADQ2LDQJA");
  const Tee& b = LoadTee("tee_0AZKWACRSY");
  // One-piece sleeves on both sides: front and back sleeve halves joined along their seam.
  PatternCorrespondenceOptions options;
  const std::vector<PanelMerge> merges = {
      {.members = {"lfsleeve", "lbsleeve"}, .merged_label = "lsleeve"},
      {.members = {"rfsleeve", "rbsleeve"}, .merged_label = "rsleeve"}};
  options.pairing.source_merges = merges;
  options.pairing.target_merges = merges;
  auto result = ComputeGarmentCorrespondence(a.mesh, b.mesh, options);
  ASSERT_TRUE(result.ok()) << result.status();
  const Quality q = Measure(*result, a, b);
  Print("tee A -> tee B, merged sleeves", *result, q);
  ASSERT_EQ(result->panels.size(), 4u);
  ExpectOneToOne(*result);
  int sleeve_markers = 0, same_half = 0;
  for (const auto& m : result->markers) {
    const std::string& la = a.labels[m.source];
    const std::string& lb = b.labels[m.target];
    if (la.find("sleeve") == std::string::npos || lb.find("sleeve") == std::string::npos) continue;
    ++sleeve_markers;
    same_half += la == lb;
  }
  std::cout << "sleeve markers " << sleeve_markers << ", same half " << same_half << "\n";
  // Joined sleeves are one panel each, so nothing but geometry keeps front halves on front
  // halves: 99.6% of the sleeve markers stay on the same half (measured 2342 of 2351; the rest
  // are on the seam joining the halves). 98% would still fail a merge that mirrors a half.
  EXPECT_GT(sleeve_markers, 2000);
  EXPECT_GE(same_half, 0.98 * sleeve_markers);
}

TEST(PatternTeesTest, SplitAtTheWaistPairsUpperWithUpperAndLowerWithLower) {
  TRYON_REQUIRE_DATA(kTees);
  const Tee& a = LoadTee("tee_0ADQ2LDQJA");
  const Tee& b = LoadTee("tee_0AZKWACRSY");
  // Front and back of both tees cut half-way up (their unit frames), as §5.2 cuts gowns at the
  // waist; the sleeves pair as before.
  PatternCorrespondenceOptions options;
  for (const std::string label : {"front", "back"}) {
    const PanelSplit split{.label = label,
                           .point = {0.5, 0.5},
                           .normal = {0, 1},
                           .positive_label = label + "_upper",
                           .negative_label = label + "_lower"};
    options.pairing.source_splits.push_back(split);
    options.pairing.target_splits.push_back(split);
  }
  auto result = ComputeGarmentCorrespondence(a.mesh, b.mesh, options);
  ASSERT_TRUE(result.ok()) << result.status();
  const Quality q = Measure(*result, a, b);
  Print("tee A -> tee B, split at the waist", *result, q);
  EXPECT_EQ(result->panels.size(), 8u);  // 4 halves + 4 sleeves
  ExpectOneToOne(*result);
  // The halves are separate panels, so no marker crosses the cut; each half still gets a dense
  // correspondence (measured 1097-1995 markers) and matched corners (measured 5-11: the cut
  // follows face edges, so its staircase adds corners on both sides).
  for (size_t i = 0; i < result->matches.size(); ++i) {
    const std::string& label = result->pairing.source.panels[result->pairing.pairs[i].source].label;
    if (label.find("_") == std::string::npos) continue;
    EXPECT_GT(result->panels[i].markers, 1000) << label;
    EXPECT_GE(result->panels[i].matched_corners, 2) << label;
  }
  EXPECT_GE(q.same_label, 0.99);
  // Upper with upper, lower with lower, read by the test from the garments' own UVs: each vertex
  // of a front or back panel is above or below the cut line of its panel's UV bounding box (the
  // frame the split is defined in). A marker whose two ends lie on different sides pairs an upper
  // half with a lower one. Vertices within 3% of the cut are left out (the cut follows face
  // edges, by the faces' centroids). Measured: 0 of 6,143 crossing the cut; a correspondence that
  // ignored the split (the unsplit run above) crosses on 5.1%, one that swapped the halves on
  // nearly all.
  const std::vector<double> ha = HalfHeights(a), hb = HalfHeights(b);
  int judged = 0, crossing = 0;
  for (const auto& m : result->markers) {
    const std::string& la = a.labels[m.source];
    if ((la != "front" && la != "back") || la != b.labels[m.target]) continue;
    const double sa = ha[m.source] - 0.5, sb = hb[m.target] - 0.5;
    if (std::abs(sa) < 0.03 || std::abs(sb) < 0.03) continue;
    ++judged;
    crossing += (sa > 0) != (sb > 0);
  }
  std::cout << "front/back markers judged " << judged << ", crossing the cut " << crossing << "\n";
  EXPECT_GT(judged, 4000);
  EXPECT_LE(crossing, 0.005 * judged);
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
  // The same pattern on both sides: no rotation, every corner matched, the deformation a no-op,
  // so every garment vertex pairs with itself (measured: all 11,442).
  for (const auto& p : result->panels) {
    EXPECT_EQ(p.rotation_degrees, 0.0);
    EXPECT_EQ(p.matched_corners, p.source_corners);
    EXPECT_EQ(p.vertex_pairs, p.source_vertices);
  }
  EXPECT_EQ(static_cast<int>(result->markers.size()), a.mesh.num_vertices());
  EXPECT_EQ(identity, static_cast<int>(result->markers.size()));
  EXPECT_EQ(q.mean_unit_distance, 0.0);
}

}  // namespace
}  // namespace tryon::pattern

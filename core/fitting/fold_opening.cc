#include "core/fitting/fold_opening.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/fitting/fit_quality.h"
#include "core/fitting/patch_layout.h"
#include "core/fitting/penetration.h"
#include "core/geometry/mesh_normals.h"
#include "core/geometry/vertex_adjacency.h"
#include "core/mesh/validate.h"
#include "core/status_macros.h"

namespace tryon::fitting {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Across a rest-flat edge (a, b): the corners c and d opposite it, and the least distance between
// them with the triangles at the minimum hinge angle.
struct Hinge {
  int c, d;
  double min_distance;
};

// Everything about the rest garment that the rounds reuse.
struct RestConstraints {
  geometry::VertexAdjacency adjacency;
  std::vector<std::array<int, 2>> fold_candidates;
  std::vector<Hinge> hinges;      // one per fold candidate, in the same order
  std::vector<double> min_area;   // per face: min_area_share of its rest area
  std::vector<int> face_offsets;  // vertex -> incident faces (CSR)
  std::vector<int> incident_faces;
  std::vector<int> pair_offsets;  // face -> the fold candidates it is in (CSR)
  std::vector<int> face_pairs;
};

Eigen::Vector3d Row(const mesh::Positions& p, int v) { return p.row(v).transpose(); }

RestConstraints BuildRestConstraints(const mesh::TriMesh& rest,
                                     std::vector<std::array<int, 2>> fold_candidates,
                                     const FoldOpeningOptions& options) {
  RestConstraints r;
  const int n = rest.num_vertices();
  r.adjacency = geometry::BuildVertexAdjacency(n, rest.faces);
  r.fold_candidates = std::move(fold_candidates);
  const double cos_min = std::cos(options.min_hinge_degrees * kPi / 180.0);
  const mesh::Positions& x = rest.positions;
  for (const auto& [f, g] : r.fold_candidates) {
    // The corner of f that g lacks is c, and the corner of g that f lacks is d.
    int c = -1, d = -1;
    for (int k = 0; k < 3; ++k) {
      const int v = rest.faces(f, k), w = rest.faces(g, k);
      if (v != rest.faces(g, 0) && v != rest.faces(g, 1) && v != rest.faces(g, 2)) c = v;
      if (w != rest.faces(f, 0) && w != rest.faces(f, 1) && w != rest.faces(f, 2)) d = w;
    }
    int a = -1;
    for (int k = 0; k < 3 && a < 0; ++k) {
      if (rest.faces(f, k) != c) a = rest.faces(f, k);
    }
    int b = -1;
    for (int k = 0; k < 3 && b < 0; ++k) {
      if (rest.faces(f, k) != c && rest.faces(f, k) != a) b = rest.faces(f, k);
    }
    // One hinge per candidate, in order (face_pairs index both); c = -1 marks none: a repeated
    // corner or a zero-length edge has nothing to keep open.
    if (c < 0 || d < 0 || a < 0 || b < 0) {
      r.hinges.push_back({-1, -1, 0.0});
      continue;
    }
    // With c and d at heights hc, hd over the edge line and feet tc, td along it, the distance
    // at interior angle psi is sqrt((tc - td)^2 + hc^2 + hd^2 - 2 hc hd cos psi).
    const Eigen::Vector3d edge = Row(x, b) - Row(x, a);
    const double length = edge.norm();
    if (!(length > 0)) {
      r.hinges.push_back({-1, -1, 0.0});
      continue;
    }
    const Eigen::Vector3d u = edge / length;
    const double tc = u.dot(Row(x, c) - Row(x, a)), td = u.dot(Row(x, d) - Row(x, a));
    const double hc = (Row(x, c) - Row(x, a) - tc * u).norm();
    const double hd = (Row(x, d) - Row(x, a) - td * u).norm();
    const double squared = (tc - td) * (tc - td) + hc * hc + hd * hd - 2 * hc * hd * cos_min;
    r.hinges.push_back({c, d, std::sqrt(std::max(0.0, squared))});
  }
  r.min_area.resize(rest.num_faces());
  r.face_offsets.assign(n + 1, 0);
  for (int f = 0; f < rest.num_faces(); ++f) {
    r.min_area[f] =
        0.5 * options.min_area_share * geometry::FaceAreaVector(x, rest.faces, f).norm();
    for (int k = 0; k < 3; ++k) ++r.face_offsets[rest.faces(f, k) + 1];
  }
  for (int v = 0; v < n; ++v) r.face_offsets[v + 1] += r.face_offsets[v];
  r.incident_faces.resize(r.face_offsets[n]);
  std::vector<int> at(r.face_offsets.begin(), r.face_offsets.end() - 1);
  for (int f = 0; f < rest.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) r.incident_faces[at[rest.faces(f, k)]++] = f;
  }
  r.pair_offsets.assign(rest.num_faces() + 1, 0);
  for (const auto& [f, g] : r.fold_candidates) ++r.pair_offsets[f + 1], ++r.pair_offsets[g + 1];
  for (int f = 0; f < rest.num_faces(); ++f) r.pair_offsets[f + 1] += r.pair_offsets[f];
  r.face_pairs.resize(r.pair_offsets.back());
  at.assign(r.pair_offsets.begin(), r.pair_offsets.end() - 1);
  for (int i = 0; i < static_cast<int>(r.fold_candidates.size()); ++i) {
    r.face_pairs[at[r.fold_candidates[i][0]]++] = i;
    r.face_pairs[at[r.fold_candidates[i][1]]++] = i;
  }
  return r;
}

int Count(const std::vector<uint8_t>& flags) {
  int count = 0;
  for (uint8_t f : flags) count += f != 0;
  return count;
}

// A region: the vertices within some rings of a cluster of folds, and the faces they touch.
struct Region {
  std::vector<int> vertices;
  std::vector<uint8_t> free;  // per garment vertex: 1 inside the region
  std::vector<int> faces;
};

Region GrowRegion(const RestConstraints& constraints, const std::vector<int>& seeds, int rings) {
  Region region;
  region.free.assign(constraints.adjacency.num_vertices(), 0);
  for (int v : seeds) region.free[v] = 1;
  region.vertices = geometry::GrowByRings(constraints.adjacency, rings, region.free);
  std::sort(region.vertices.begin(), region.vertices.end());  // a fixed sweep order
  for (int v : region.vertices) {
    for (int i = constraints.face_offsets[v]; i < constraints.face_offsets[v + 1]; ++i) {
      region.faces.push_back(constraints.incident_faces[i]);
    }
  }
  std::sort(region.faces.begin(), region.faces.end());
  region.faces.erase(std::unique(region.faces.begin(), region.faces.end()), region.faces.end());
  return region;
}

// The constraints touching one region, projected in turn (Gauss-Seidel).
class RegionProjector {
 public:
  RegionProjector(const mesh::TriMesh& rest, const RestConstraints& constraints,
                  const Region& region)
      : rest_(rest),
        free_(region.free),
        constraints_(constraints),
        corner_index_(rest.num_vertices(), -1) {
    const geometry::VertexAdjacency& adjacency = constraints.adjacency;
    for (int v : region.vertices) {
      for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
        const int w = adjacency.neighbors[i];
        if (free_[w] && w < v) continue;  // listed once, from its lower free end
        edges_.push_back({v, w, (rest.positions.row(v) - rest.positions.row(w)).norm()});
      }
    }
    for (int f : region.faces) {
      faces_.push_back({f, constraints.min_area[f]});
      for (int k = 0; k < 3; ++k) {
        const int c = rest.faces(f, k);
        if (corner_index_[c] >= 0) continue;
        corner_index_[c] = static_cast<int>(corners_.size());
        corners_.push_back(c);
      }
      for (int i = constraints.pair_offsets[f]; i < constraints.pair_offsets[f + 1]; ++i) {
        const Hinge& h = constraints.hinges[constraints.face_pairs[i]];
        if (h.c >= 0 && (free_[h.c] || free_[h.d])) hinges_.push_back(h);
      }
    }
    // The faces around the corners (some outside the region), each once, for the normals.
    std::vector<int> face_slot(rest.num_faces(), -1);
    corner_face_offsets_.push_back(0);
    for (int c : corners_) {
      for (int k = constraints.face_offsets[c]; k < constraints.face_offsets[c + 1]; ++k) {
        const int f = constraints.incident_faces[k];
        if (face_slot[f] < 0) {
          face_slot[f] = static_cast<int>(normal_faces_.size());
          normal_faces_.push_back(f);
        }
        corner_faces_.push_back(face_slot[f]);
      }
      corner_face_offsets_.push_back(static_cast<int>(corner_faces_.size()));
    }
    face_cross_.resize(normal_faces_.size());
    normal_.resize(corners_.size());
    // A hinge is listed by both its faces: keep it once.
    std::sort(hinges_.begin(), hinges_.end(),
              [](const Hinge& a, const Hinge& b) { return a.c != b.c ? a.c < b.c : a.d < b.d; });
    hinges_.erase(
        std::unique(hinges_.begin(), hinges_.end(),
                    [](const Hinge& a, const Hinge& b) { return a.c == b.c && a.d == b.d; }),
        hinges_.end());
  }

  // One Gauss-Seidel sweep: edges, then hinges, then areas (each projection sees the moves of
  // the ones before it).
  // Returns the longest single move it made (a sweep that moves nothing more has converged).
  double Sweep(mesh::Positions& x) {
    moved_ = 0;
    for (const Edge& e : edges_) ProjectDistance(x, e.a, e.b, e.length, /*at_least=*/false);
    for (const Hinge& h : hinges_) ProjectDistance(x, h.c, h.d, h.min_distance, /*at_least=*/true);
    // The local surface orientation per corner, for the signed areas: the area-weighted normal of
    // its incident faces (each face's cross product computed once).
    for (size_t i = 0; i < normal_faces_.size(); ++i) {
      face_cross_[i] = geometry::FaceAreaVector(x, rest_.faces, normal_faces_[i]);
    }
    for (size_t i = 0; i < corners_.size(); ++i) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (int k = corner_face_offsets_[i]; k < corner_face_offsets_[i + 1]; ++k) {
        sum += face_cross_[corner_faces_[k]];
      }
      normal_[i] = sum;
    }
    for (const FaceFloor& face : faces_) ProjectArea(x, face);
    // Last, so that a sweep always ends outside the skin's planes.
    for (const Contact& c : contacts_) {
      const double height = (Row(x, c.vertex) - c.point).dot(c.outward);
      if (height < clearance_) {
        x.row(c.vertex) += ((clearance_ - height) * c.outward).transpose();
        moved_ = std::max(moved_, clearance_ - height);
      }
    }
    return moved_;
  }

  double MeanRestEdge() const {
    double sum = 0;
    for (const Edge& e : edges_) sum += e.length;
    return edges_.empty() ? 0.0 : sum / static_cast<double>(edges_.size());
  }

  // The body near each region vertex, as the plane of the closest skin (penetration.h's
  // SkinUnder without the crease rule: a folded region's normals are noise, and the skins the
  // rule chose by them threw vertices through the fold: 23 of 32 noisy tee fits ended without a
  // fold with it, 31 without): a sweep keeps the vertex `clearance` above it.
  struct Contact {
    int vertex;
    Eigen::Vector3d point, outward;
  };
  void SetContacts(std::vector<Contact> contacts, double clearance) {
    contacts_ = std::move(contacts);
    clearance_ = clearance;
  }

 private:
  struct Edge {
    int a, b;
    double length;
  };
  struct FaceFloor {
    int face;
    double min_area;
  };

  // Moves the free ends of (i, j) to put them `length` apart (or at least that far).
  void ProjectDistance(mesh::Positions& x, int i, int j, double length, bool at_least) {
    const double wi = free_[i] ? 1.0 : 0.0, wj = free_[j] ? 1.0 : 0.0;
    if (wi + wj == 0) return;
    const Eigen::Vector3d delta = Row(x, i) - Row(x, j);
    const double current = delta.norm();
    if (!(current > 1e-12)) return;  // coincident: no direction to push along
    const double violation = current - length;
    if (at_least && violation >= 0) return;
    const Eigen::Vector3d step = (violation / ((wi + wj) * current)) * delta;
    x.row(i) -= (wi * step).transpose();
    x.row(j) += (wj * step).transpose();
    moved_ = std::max(moved_, std::abs(violation) / (wi + wj));
  }

  // Signed area along m (the mean corner normal) at least face.min_area: the gradient of
  // 0.5 m . ((b - a) x (c - a)) with respect to a is 0.5 (b - c) x m, and cyclically.
  void ProjectArea(mesh::Positions& x, const FaceFloor& face) {
    const int f = face.face;
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) m += normal_[corner_index_[rest_.faces(f, k)]];
    const double norm = m.norm();
    if (!(norm > 0)) return;
    m /= norm;
    const double area = 0.5 * m.dot(geometry::FaceAreaVector(x, rest_.faces, f));
    const double violation = area - face.min_area;
    if (violation >= 0) return;
    std::array<Eigen::Vector3d, 3> gradient;
    double weighted = 0;
    for (int k = 0; k < 3; ++k) {
      const int a = rest_.faces(f, (k + 1) % 3), b = rest_.faces(f, (k + 2) % 3);
      gradient[k] = 0.5 * (Row(x, a) - Row(x, b)).cross(m);
      if (free_[rest_.faces(f, k)]) weighted += gradient[k].squaredNorm();
    }
    if (!(weighted > 1e-24)) return;
    for (int k = 0; k < 3; ++k) {
      const int v = rest_.faces(f, k);
      if (!free_[v]) continue;
      const Eigen::Vector3d step = (violation / weighted) * gradient[k];
      x.row(v) -= step.transpose();
      moved_ = std::max(moved_, step.norm());
    }
  }

  const mesh::TriMesh& rest_;
  const std::vector<uint8_t>& free_;
  const RestConstraints& constraints_;
  std::vector<Edge> edges_;
  std::vector<Hinge> hinges_;
  std::vector<FaceFloor> faces_;
  std::vector<int> corners_;
  std::vector<int> normal_faces_;  // the faces around the corners
  std::vector<Eigen::Vector3d> face_cross_;
  std::vector<int> corner_face_offsets_, corner_faces_;  // corner -> slots in normal_faces_
  double moved_ = 0;
  std::vector<Eigen::Vector3d> normal_;
  std::vector<int> corner_index_;  // vertex -> its index in corners_, or -1
  std::vector<Contact> contacts_;
  double clearance_ = 0;
};

// What a region's acceptance compares: the flipped faces among the faces it touches and its torn
// edges (the only ones its vertices' moves can change).
struct LocalCounts {
  int flipped = 0;
  int torn = 0;
  double longest = 1.0, shortest = 1.0;  // extreme edge ratios, current / rest
};

// Shrinking is not tearing: cloth takes compression by buckling, and the area floor keeps
// triangles from collapsing, so an edge may shrink to half its rest length (the exact tee onto
// MakeHuman's last fold opened only with one edge going from 0.63 to 0.56 of its length).
constexpr double kShortest = 0.5;

// Fewer flipped triangles, no more torn edges and no deeper tear (an edge may move within the
// bounds, and shrink to kShortest); the caller adds the body (no more vertices inside).
bool Improves(const LocalCounts& after, const LocalCounts& before, double max_stretch) {
  return after.flipped < before.flipped && after.torn <= before.torn &&
         after.longest <= std::max(before.longest, max_stretch) &&
         after.shortest >= std::min(before.shortest, kShortest);
}

}  // namespace

absl::StatusOr<FoldOpeningReport> OpenFolds(const mesh::TriMesh& rest, mesh::Positions& positions,
                                            const geometry::TriangleIndex* body,
                                            const FoldOpeningOptions& options,
                                            const util::CancelToken& cancel) {
  if (positions.rows() != rest.num_vertices() || !positions.allFinite()) {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh '", rest.name, "': fold opening got ", positions.rows(),
                     " positions for ", rest.num_vertices(), " vertices (or non-finite)"));
  }
  RETURN_IF_ERROR(mesh::ValidateStructure(rest));  // faces in range before anything indexes them
  if (!(options.min_hinge_degrees > 0 && options.min_hinge_degrees < 180) ||
      !(options.min_area_share >= 0 && options.min_area_share <= 1) || options.rings < 0 ||
      options.max_rings < options.rings || options.sweeps_per_ring < 0 || options.max_rounds < 0 ||
      !(options.max_stretch > 1) || !(options.clearance >= 0)) {
    return absl::InvalidArgumentError(
        "fold opening needs min_hinge_degrees in (0, 180), min_area_share in [0, 1], "
        "0 <= rings <= max_rings, non-negative sweeps_per_ring and max_rounds, max_stretch > 1 and "
        "clearance >= 0");
  }
  FoldOpeningReport report;
  std::vector<std::array<int, 2>> candidates = FoldCandidates(rest);
  std::vector<uint8_t> flipped = FlippedFaces(rest, candidates, positions);
  report.flipped_before = report.flipped_after = Count(flipped);
  if (report.flipped_before == 0) return report;  // the usual case: nothing to build

  const int n = rest.num_vertices();
  const RestConstraints constraints = BuildRestConstraints(rest, std::move(candidates), options);
  const geometry::VertexAdjacency& adjacency = constraints.adjacency;
  const bool collide = body != nullptr && body->num_faces() > 0;

  auto count = [&](const mesh::Positions& x, const Region& region) {
    LocalCounts counts;
    for (int f : region.faces) {
      for (int i = constraints.pair_offsets[f]; i < constraints.pair_offsets[f + 1]; ++i) {
        if (PairFlipped(rest.faces, x, constraints.fold_candidates[constraints.face_pairs[i]])) {
          ++counts.flipped;
          break;
        }
      }
    }
    for (int v : region.vertices) {
      for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
        const int w = adjacency.neighbors[i];
        if (region.free[w] && w < v) continue;  // counted from its lower end
        const double rest_length = (rest.positions.row(v) - rest.positions.row(w)).norm();
        if (!(rest_length > 0)) continue;
        const double ratio = (x.row(v) - x.row(w)).norm() / rest_length;
        counts.torn += ratio > options.max_stretch || ratio * options.max_stretch < 1;
        counts.longest = std::max(counts.longest, ratio);
        counts.shortest = std::min(counts.shortest, ratio);
      }
    }
    return counts;
  };
  auto contacts = [&](const mesh::Positions& x, const Region& region) {
    std::vector<RegionProjector::Contact> found;
    for (int v : region.vertices) {
      geometry::TriangleIndex::Hit hit;
      Eigen::Vector3d outward;
      SkinUnder(*body, Row(x, v), /*garment_normal=*/nullptr, &hit, &outward);
      if (hit.face >= 0 && outward.allFinite()) found.push_back({v, hit.point, outward});
    }
    return found;
  };
  auto inside = [&](const mesh::Positions& x, const Region& region) {
    int count = 0;
    for (int v : region.vertices) count += body->SignedDistance(Row(x, v)) < 0;
    return count;
  };

  // Groups that no attempt opened in the last pass, the vertices moved in it and in this one.
  std::vector<std::vector<int>> failed_before;
  std::vector<uint8_t> moved_before(n, 0), moved(n, 0);
  while (Count(flipped) > 0 && report.rounds < options.max_rounds) {
    ++report.rounds;
    std::vector<uint8_t> corners(n, 0);
    for (int f = 0; f < rest.num_faces(); ++f) {
      if (!flipped[f]) continue;
      for (int k = 0; k < 3; ++k) corners[rest.faces(f, k)] = 1;
    }
    // Each group of folds on its own: one that cannot be opened does not hold back the others.
    bool any = false;
    std::vector<std::vector<int>> failed;
    for (std::vector<int>& cluster : geometry::FlaggedGroups(adjacency, corners)) {
      RETURN_IF_ERROR(cancel.Check());
      // The same group failed last pass and nothing within its reach has moved since: the
      // attempts would repeat exactly.
      if (std::find(failed_before.begin(), failed_before.end(), cluster) != failed_before.end()) {
        const Region reach = GrowRegion(constraints, cluster, options.max_rings + 1);
        if (std::none_of(reach.vertices.begin(), reach.vertices.end(),
                         [&](int v) { return moved[v] || moved_before[v]; })) {
          failed.push_back(std::move(cluster));
          continue;
        }
      }
      bool opened = false;
      for (int rings = options.rings; rings <= options.max_rings && !opened; ++rings) {
        const Region region = GrowRegion(constraints, cluster, rings);
        const LocalCounts before = count(positions, region);
        if (before.flipped == 0) {  // opened by a neighbouring group's region
          opened = true;
          break;
        }
        RegionProjector projector(rest, constraints, region);
        // Converged: no move over a thousandth of the region's mean rest edge in a sweep.
        const double converged = 1e-3 * projector.MeanRestEdge();
        if (collide) projector.SetContacts(contacts(positions, region), options.clearance);
        // Two starts: the region as it is, then laid out again from its border (patch_layout.h),
        // which unfolds what the projections alone would only push about.
        bool improved = false;
        mesh::Positions trial;
        for (int start = 0; start < 2 && !improved; ++start) {
          trial = positions;
          if (start == 1) RETURN_IF_ERROR(LayOutFromBorder(rest, adjacency, region.free, trial));
          // A projection travels about one ring per sweep: wider regions get more sweeps.
          const int sweeps = options.sweeps_per_ring * (rings + 1);
          for (int sweep = 0; sweep < sweeps; ++sweep) {
            if (projector.Sweep(trial) < converged) break;
          }
          const LocalCounts after = count(trial, region);
          improved = Improves(after, before, options.max_stretch);
          // The body queries last, and only for an attempt that passed the rest.
          if (improved && collide) improved = inside(trial, region) <= inside(positions, region);
        }
        if (improved) {
          for (int v : region.vertices) {
            positions.row(v) = trial.row(v);
            moved[v] = 1;
          }
          any = opened = true;
          ++report.kept;
        }
      }
      if (!opened) failed.push_back(std::move(cluster));
    }
    flipped = FlippedFaces(rest, constraints.fold_candidates, positions);
    if (!any) break;
    failed_before = std::move(failed);
    moved_before.swap(moved);
    std::fill(moved.begin(), moved.end(), 0);
  }
  report.flipped_after = Count(flipped);
  return report;
}

}  // namespace tryon::fitting

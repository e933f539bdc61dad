#include "core/fitting/body_segmentation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include "absl/strings/str_cat.h"
#include "core/geometry/connected_components.h"
#include "core/geometry/vertex_adjacency.h"
#include "core/status_macros.h"

namespace tryon::fitting {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

absl::Status Invalid(const mesh::TriMesh& body, const std::string& why) {
  return absl::InvalidArgumentError(absl::StrCat("body '", body.name, "': ", why));
}

absl::Status CheckMesh(const mesh::TriMesh& body) {
  if (body.num_vertices() == 0 || body.num_faces() == 0) return Invalid(body, "is empty");
  if (!body.positions.allFinite()) return Invalid(body, "has non-finite positions");
  if (body.faces.minCoeff() < 0 || body.faces.maxCoeff() >= body.num_vertices()) {
    return Invalid(body, "has a face index out of range");
  }
  return absl::OkStatus();
}

}  // namespace

const char* BodyPartName(BodyPart part) {
  switch (part) {
    case BodyPart::kHead:
      return "head";
    case BodyPart::kTorso:
      return "torso";
    case BodyPart::kLeftArm:
      return "left_arm";
    case BodyPart::kRightArm:
      return "right_arm";
    case BodyPart::kLeftLeg:
      return "left_leg";
    case BodyPart::kRightLeg:
      return "right_leg";
  }
  return "unknown";
}

int BodySegmentation::Count(BodyPart p) const {
  return static_cast<int>(
      std::count(vertex_part.begin(), vertex_part.end(), static_cast<uint8_t>(p)));
}

absl::StatusOr<BodySegmentation> SegmentBodyBySkinWeights(const mesh::TriMesh& body,
                                                          const body::Skeleton& skeleton,
                                                          const body::SkinWeights& weights,
                                                          const SkeletonPartBones& bones) {
  RETURN_IF_ERROR(CheckMesh(body));
  if (weights.num_vertices() != body.num_vertices() || weights.max_influences() == 0) {
    return Invalid(body, absl::StrCat("has ", body.num_vertices(), " vertices but the weights ",
                                      weights.num_vertices()));
  }
  // Part of every bone: the nearest listed ancestor (bones come parents first).
  std::vector<int> bone_part(skeleton.num_bones(), static_cast<int>(BodyPart::kTorso));
  std::vector<int> root_part(skeleton.num_bones(), -1);
  const std::pair<const std::vector<std::string>*, BodyPart> lists[] = {
      {&bones.head, BodyPart::kHead},
      {&bones.left_arm, BodyPart::kLeftArm},
      {&bones.right_arm, BodyPart::kRightArm},
      {&bones.left_leg, BodyPart::kLeftLeg},
      {&bones.right_leg, BodyPart::kRightLeg}};
  for (const auto& [names, part] : lists) {
    for (const std::string& name : *names) {
      const int b = skeleton.FindBone(name);
      if (b < 0) return Invalid(body, absl::StrCat("skeleton has no bone '", name, "'"));
      root_part[b] = static_cast<int>(part);
    }
  }
  for (int b = 0; b < skeleton.num_bones(); ++b) {
    const int parent = skeleton.bone(b).parent;
    if (root_part[b] >= 0) {
      bone_part[b] = root_part[b];
    } else if (parent >= 0) {
      bone_part[b] = bone_part[parent];
    }
  }
  BodySegmentation out;
  out.method = "skin_weights";
  out.vertex_part.resize(body.num_vertices());
  for (int v = 0; v < body.num_vertices(); ++v) {
    // Rows are sorted by decreasing weight: the first influence is the argmax.
    const int bone = weights.bones(v, 0);
    if (bone < 0 || bone >= skeleton.num_bones()) {
      return Invalid(body, absl::StrCat("vertex ", v, " has no valid bone"));
    }
    out.vertex_part[v] = static_cast<uint8_t>(bone_part[bone]);
  }
  return out;
}

absl::StatusOr<Eigen::VectorXd> HeatGeodesicDistance(const mesh::TriMesh& mesh, int source,
                                                     const HeatGeodesicOptions& options,
                                                     const util::CancelToken& cancel) {
  RETURN_IF_ERROR(CheckMesh(mesh));
  const int n_all = mesh.num_vertices();
  if (source < 0 || source >= n_all) {
    return Invalid(mesh, absl::StrCat("geodesic source ", source, " out of range"));
  }
  // Work on the source's connected component only (other components are unreachable).
  const geometry::Components comps = geometry::ConnectedComponents(n_all, mesh.faces);
  const int comp = comps.vertex_component[source];
  std::vector<int> local(n_all, -1);
  int n = 0;
  for (int v = 0; v < n_all; ++v) {
    if (comps.vertex_component[v] == comp) local[v] = n++;
  }
  std::vector<Eigen::Vector3i> faces;
  faces.reserve(mesh.num_faces());
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const int a = mesh.faces(f, 0);
    if (local[a] < 0) continue;
    faces.emplace_back(local[a], local[mesh.faces(f, 1)], local[mesh.faces(f, 2)]);
  }
  std::vector<Eigen::Vector3d> x(n);
  for (int v = 0; v < n_all; ++v) {
    if (local[v] >= 0) x[local[v]] = mesh.positions.row(v).transpose();
  }
  // Cotangent Laplacian (positive semi-definite convention) and lumped mass.
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(faces.size() * 12);
  Eigen::VectorXd mass = Eigen::VectorXd::Zero(n);
  std::vector<Eigen::Vector3d> cots(faces.size());  // cot of the angle at each corner
  double edge_sum = 0;
  for (size_t f = 0; f < faces.size(); ++f) {
    const Eigen::Vector3i& t = faces[f];
    const double area2 = (x[t[1]] - x[t[0]]).cross(x[t[2]] - x[t[0]]).norm();
    for (int k = 0; k < 3; ++k) {
      const int i = t[k], j = t[(k + 1) % 3], o = t[(k + 2) % 3];
      const Eigen::Vector3d a = x[i] - x[o], b = x[j] - x[o];
      const double c = area2 > 0 ? a.dot(b) / area2 : 0.0;  // cot at o, opposite edge ij
      cots[f][(k + 2) % 3] = c;
      triplets.emplace_back(i, j, -0.5 * c);
      triplets.emplace_back(j, i, -0.5 * c);
      triplets.emplace_back(i, i, 0.5 * c);
      triplets.emplace_back(j, j, 0.5 * c);
      mass[i] += area2 / 6.0;
      edge_sum += (x[i] - x[j]).norm();
    }
  }
  if (faces.empty() || !(edge_sum > 0)) return Invalid(mesh, "is degenerate (no edge length)");
  const double h = edge_sum / (3.0 * faces.size());
  const double t = options.time_factor * h * h;
  Eigen::SparseMatrix<double> laplacian(n, n);
  laplacian.setFromTriplets(triplets.begin(), triplets.end());
  Eigen::SparseMatrix<double> heat = laplacian * t;
  for (int v = 0; v < n; ++v) heat.coeffRef(v, v) += std::max(mass[v], 1e-12 * h * h);
  // The heat and Poisson matrices share one sparsity pattern: analyse once, factor twice.
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
  solver.analyzePattern(heat);
  solver.factorize(heat);
  if (solver.info() != Eigen::Success) return Invalid(mesh, "heat system did not factor");
  Eigen::VectorXd delta = Eigen::VectorXd::Zero(n);
  delta[local[source]] = 1.0;
  const Eigen::VectorXd u = solver.solve(delta);
  RETURN_IF_ERROR(cancel.Check());
  // Normalised negative gradient per face, then its integrated divergence per vertex.
  Eigen::VectorXd divergence = Eigen::VectorXd::Zero(n);
  for (size_t f = 0; f < faces.size(); ++f) {
    const Eigen::Vector3i& tri = faces[f];
    const Eigen::Vector3d normal = (x[tri[1]] - x[tri[0]]).cross(x[tri[2]] - x[tri[0]]);
    const double area2 = normal.norm();
    if (!(area2 > 0)) continue;
    const Eigen::Vector3d nn = normal / area2;
    Eigen::Vector3d grad = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d e = x[tri[(k + 2) % 3]] - x[tri[(k + 1) % 3]];
      grad += u[tri[k]] * nn.cross(e);
    }
    const double norm = grad.norm();
    if (!(norm > 0)) continue;
    const Eigen::Vector3d field = -grad / norm;
    for (int k = 0; k < 3; ++k) {
      const int i = tri[k], j = tri[(k + 1) % 3], o = tri[(k + 2) % 3];
      const Eigen::Vector3d e1 = x[j] - x[i], e2 = x[o] - x[i];
      // cot at o is opposite e1 (edge ij); cot at j is opposite e2 (edge io).
      divergence[i] +=
          0.5 * (cots[f][(k + 2) % 3] * e1.dot(field) + cots[f][(k + 1) % 3] * e2.dot(field));
    }
  }
  Eigen::SparseMatrix<double> poisson = laplacian;
  poisson.coeffRef(local[source], local[source]) += 1.0;  // pins the free constant
  solver.factorize(poisson);
  if (solver.info() != Eigen::Success) return Invalid(mesh, "Poisson system did not factor");
  Eigen::VectorXd phi = solver.solve(-divergence);
  phi.array() -= phi[local[source]];
  if (phi.sum() < 0) phi = -phi;
  if (!phi.allFinite()) return Invalid(mesh, "geodesic distance is not finite");
  Eigen::VectorXd out = Eigen::VectorXd::Constant(n_all, kInf);
  for (int v = 0; v < n_all; ++v) {
    if (local[v] >= 0) out[v] = std::max(0.0, phi[local[v]]);
  }
  return out;
}

namespace {

// Union-find with path halving.
int Find(std::vector<int>& parent, int a) {
  while (parent[a] != a) {
    parent[a] = parent[parent[a]];
    a = parent[a];
  }
  return a;
}

// Perimeter of the iso-contours {morse = levels[l]}, summed over faces.
std::vector<double> ContourPerimeters(const mesh::TriMesh& body, const Eigen::VectorXd& morse,
                                      const std::vector<double>& levels) {
  std::vector<double> perimeter(levels.size(), 0.0);
  if (levels.empty()) return perimeter;
  const double step = levels.size() > 1 ? levels[1] - levels[0] : 1.0;
  for (int f = 0; f < body.num_faces(); ++f) {
    int c[3] = {body.faces(f, 0), body.faces(f, 1), body.faces(f, 2)};
    std::sort(c, c + 3, [&](int a, int b) { return morse[a] < morse[b]; });
    const double d0 = morse[c[0]], d1 = morse[c[1]], d2 = morse[c[2]];
    if (!std::isfinite(d2) || !(d2 > d0)) continue;
    const Eigen::Vector3d p0 = body.positions.row(c[0]), p1 = body.positions.row(c[1]),
                          p2 = body.positions.row(c[2]);
    const int first = std::max(0, static_cast<int>(std::ceil((d0 - levels[0]) / step)));
    for (int l = first; l < static_cast<int>(levels.size()) && levels[l] < d2; ++l) {
      const double t = levels[l];
      if (t <= d0) continue;
      const Eigen::Vector3d a = p0 + (t - d0) / (d2 - d0) * (p2 - p0);  // on the long edge
      const Eigen::Vector3d b = t < d1 ? p0 + (t - d0) / (d1 - d0) * (p1 - p0)
                                       : p1 + (t - d1) / std::max(d2 - d1, 1e-300) * (p2 - p1);
      perimeter[l] += (a - b).norm();
    }
  }
  return perimeter;
}

// Keeps each part's largest edge-connected piece; the vertices of smaller pieces (a few stray
// vertices of a sweep tie, a skin-weight island) join the part most of their neighbours have.
void KeepLargestPiecePerPart(const geometry::VertexAdjacency& adjacency,
                             std::vector<uint8_t>& part) {
  const int n = adjacency.num_vertices();
  std::vector<int> piece(n, -1), piece_size;
  std::vector<uint8_t> piece_part;
  std::vector<int> stack;
  for (int s = 0; s < n; ++s) {
    if (piece[s] >= 0) continue;
    const int id = static_cast<int>(piece_size.size());
    piece_size.push_back(0);
    piece_part.push_back(part[s]);
    stack.assign(1, s);
    piece[s] = id;
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      ++piece_size[id];
      for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
        const int w = adjacency.neighbors[i];
        if (piece[w] < 0 && part[w] == part[s]) {
          piece[w] = id;
          stack.push_back(w);
        }
      }
    }
  }
  std::vector<int> largest(kNumBodyParts, -1);
  for (int id = 0; id < static_cast<int>(piece_size.size()); ++id) {
    int& best = largest[piece_part[id]];
    if (best < 0 || piece_size[id] > piece_size[best]) best = id;
  }
  // Relabel stray pieces from their kept neighbours, growing inwards until nothing changes.
  for (bool changed = true; changed;) {
    changed = false;
    for (int v = 0; v < n; ++v) {
      if (piece[v] < 0 || largest[piece_part[piece[v]]] == piece[v]) continue;
      int votes[kNumBodyParts] = {0};
      for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
        const int w = adjacency.neighbors[i];
        if (piece[w] < 0 || largest[piece_part[piece[w]]] == piece[w]) ++votes[part[w]];
      }
      const int best = static_cast<int>(std::max_element(votes, votes + kNumBodyParts) - votes);
      if (votes[best] == 0) continue;
      part[v] = static_cast<uint8_t>(best);
      piece[v] = -1;  // kept from now on
      changed = true;
    }
  }
}

}  // namespace

absl::StatusOr<BodySegmentation> SegmentBodyByMorse(const mesh::TriMesh& body,
                                                    const MorseSegmentationOptions& options,
                                                    const util::CancelToken& cancel) {
  RETURN_IF_ERROR(CheckMesh(body));
  const int n = body.num_vertices();
  const Eigen::Vector3d up = options.up.normalized();
  int head_top = options.head_top;
  if (head_top < 0) {
    (body.positions * up).maxCoeff(&head_top);
  } else if (head_top >= n) {
    return Invalid(body, absl::StrCat("head_top ", head_top, " out of range"));
  }
  ASSIGN_OR_RETURN(Eigen::VectorXd morse,
                   HeatGeodesicDistance(body, head_top, options.heat, cancel));
  // Vertices no face uses are ignored; any other unreachable vertex means several pieces.
  std::vector<char> used(n, 0);
  for (int f = 0; f < body.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) used[body.faces(f, k)] = 1;
  }
  for (int v = 0; v < n; ++v) {
    if (used[v] && !std::isfinite(morse[v])) {
      return Invalid(body, "is not one connected piece (Morse segmentation needs one surface)");
    }
  }
  const geometry::VertexAdjacency adjacency = geometry::BuildVertexAdjacency(n, body.faces);
  std::vector<int> order;
  order.reserve(n);
  for (int v = 0; v < n; ++v) {
    if (used[v]) order.push_back(v);
  }
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return morse[a] != morse[b] ? morse[a] > morse[b] : a < b; });
  const double max_distance = morse[order.front()];
  const double threshold = options.persistence * max_distance;

  // Sweep from the far ends towards the head. Each component carries the label of the branch it
  // currently is; a long-lived branch that dies (elder rule) closes both labels and the merged
  // component starts a new trunk label. Short-lived branches are aliased to their survivor.
  struct Label {
    bool leaf = false;
    int alias = -1;
    bool closed = false;
    double close_level = 0;
    int closed_with = -1;    // the other label of the closing merge
    double persistence = 0;  // birth - close level of the closing merge
  };
  std::vector<Label> labels;
  std::vector<int> parent(n, -1), root_label(n, -1), vertex_label(n, -1);
  std::vector<double> birth(n, 0);
  for (int v : order) {
    int survivor = -1;
    std::vector<int> roots;
    for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
      const int w = adjacency.neighbors[i];
      if (parent[w] < 0) continue;
      const int r = Find(parent, w);
      if (std::find(roots.begin(), roots.end(), r) == roots.end()) roots.push_back(r);
    }
    if (roots.empty()) {
      parent[v] = v;
      birth[v] = morse[v];
      root_label[v] = static_cast<int>(labels.size());
      labels.push_back(Label{.leaf = true});
      vertex_label[v] = root_label[v];
      continue;
    }
    for (int r : roots) {
      if (survivor < 0 || birth[r] > birth[survivor]) survivor = r;
    }
    for (int r : roots) {
      if (r == survivor) continue;
      if (birth[r] - morse[v] >= threshold) {
        const int a = root_label[r], b = root_label[survivor];
        labels[a].closed = labels[b].closed = true;
        labels[a].close_level = labels[b].close_level = morse[v];
        labels[a].persistence = birth[r] - morse[v];
        labels[b].persistence = birth[survivor] - morse[v];
        labels[a].closed_with = b;
        labels[b].closed_with = a;
        root_label[survivor] = static_cast<int>(labels.size());
        labels.push_back(Label{});
      } else {
        labels[root_label[r]].alias = root_label[survivor];
      }
      parent[r] = survivor;
    }
    parent[v] = survivor;
    vertex_label[v] = root_label[survivor];
  }
  RETURN_IF_ERROR(cancel.Check());
  std::vector<int> limbs;
  for (int l = 0; l < static_cast<int>(labels.size()); ++l) {
    if (labels[l].leaf && labels[l].closed) limbs.push_back(l);
  }
  if (limbs.size() != 4) {
    std::string found;
    for (int l : limbs) {
      absl::StrAppend(&found, found.empty() ? "" : ", ", "ending at level ", labels[l].close_level,
                      " after ", labels[l].persistence);
    }
    return Invalid(body, absl::StrCat("the Morse sweep found ", limbs.size(),
                                      " limbs instead of 4 (arms touching the body or not a "
                                      "human shape?): ",
                                      found));
  }
  auto resolve = [&](int l) {
    while (labels[l].alias >= 0) l = labels[l].alias;
    return l;
  };
  std::vector<int> legs, arms;
  for (int l : limbs) {
    const int other = labels[l].closed_with;
    (std::find(limbs.begin(), limbs.end(), other) != limbs.end() ? legs : arms).push_back(l);
  }
  if (legs.size() != 2) return Invalid(body, "no two limbs meet at a crotch");
  BodySegmentation out;
  out.method = "morse";
  out.head_top = head_top;
  out.crotch_level = labels[legs[0]].close_level;
  out.armpit_level = std::min(labels[arms[0]].close_level, labels[arms[1]].close_level);

  // I_neck: the least-perimeter iso-contour between the head's widest contour and the armpits.
  const int num_levels = std::max(8, options.perimeter_levels);
  std::vector<double> levels(num_levels);
  for (int l = 0; l < num_levels; ++l) levels[l] = out.armpit_level * (l + 1) / (num_levels + 1);
  const std::vector<double> perimeter = ContourPerimeters(body, morse, levels);
  const int head_end = static_cast<int>(0.7 * num_levels);
  const int widest = static_cast<int>(
      std::max_element(perimeter.begin(), perimeter.begin() + head_end) - perimeter.begin());
  const int neck = static_cast<int>(std::min_element(perimeter.begin() + widest, perimeter.end()) -
                                    perimeter.begin());
  out.neck_level = levels[neck];

  // Left or right by the side of up x front the limb's centroid lies on, from the trunk's.
  const Eigen::Vector3d left = up.cross(options.front).normalized();
  std::vector<int> final_label(labels.size());
  for (int l = 0; l < static_cast<int>(labels.size()); ++l) final_label[l] = resolve(l);
  std::vector<Eigen::Vector3d> centroid(labels.size(), Eigen::Vector3d::Zero());
  std::vector<int> count(labels.size(), 0);
  Eigen::Vector3d trunk = Eigen::Vector3d::Zero();
  int trunk_count = 0;
  for (int v : order) {
    const int l = final_label[vertex_label[v]];
    centroid[l] += body.positions.row(v).transpose();
    ++count[l];
    if (!labels[l].leaf) {
      trunk += body.positions.row(v).transpose();
      ++trunk_count;
    }
  }
  trunk /= std::max(1, trunk_count);
  auto side = [&](int l) { return (centroid[l] / std::max(1, count[l]) - trunk).dot(left); };
  if (side(legs[0]) < side(legs[1])) std::swap(legs[0], legs[1]);
  if (side(arms[0]) < side(arms[1])) std::swap(arms[0], arms[1]);
  std::vector<int> part_of_label(labels.size(), -1);
  part_of_label[legs[0]] = static_cast<int>(BodyPart::kLeftLeg);
  part_of_label[legs[1]] = static_cast<int>(BodyPart::kRightLeg);
  part_of_label[arms[0]] = static_cast<int>(BodyPart::kLeftArm);
  part_of_label[arms[1]] = static_cast<int>(BodyPart::kRightArm);
  out.vertex_part.assign(n, static_cast<uint8_t>(BodyPart::kTorso));
  for (int v : order) {
    const int p = part_of_label[final_label[vertex_label[v]]];
    if (p >= 0) {
      out.vertex_part[v] = static_cast<uint8_t>(p);
    } else if (morse[v] < out.neck_level) {
      out.vertex_part[v] = static_cast<uint8_t>(BodyPart::kHead);
    }
  }
  KeepLargestPiecePerPart(adjacency, out.vertex_part);
  out.morse = std::move(morse);
  return out;
}

absl::StatusOr<BodyUnits> DetectBodyUnits(const mesh::TriMesh& body, const Eigen::Vector3d& up) {
  if (body.num_vertices() == 0) return Invalid(body, "is empty");
  const Eigen::VectorXd height = body.positions * up.normalized();
  const double extent = height.maxCoeff() - height.minCoeff();
  if (extent >= 0.5 && extent <= 2.6) return BodyUnits::kMetres;
  if (extent >= 500 && extent <= 2600) return BodyUnits::kMillimetres;
  return Invalid(body, absl::StrCat("is ", extent, " tall: neither metres (0.5-2.6) nor ",
                                    "millimetres (500-2600)"));
}

std::vector<int> PartBorderRings(const geometry::VertexAdjacency& adjacency,
                                 const BodySegmentation& segmentation, int rings) {
  const int n = adjacency.num_vertices();
  std::vector<int> ring(n, -1);
  std::vector<int> frontier;
  for (int v = 0; v < n && rings > 0; ++v) {
    for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
      if (segmentation.vertex_part[adjacency.neighbors[i]] != segmentation.vertex_part[v]) {
        ring[v] = 0;
        frontier.push_back(v);
        break;
      }
    }
  }
  for (int r = 1; r < rings; ++r) {
    std::vector<int> next;
    for (int v : frontier) {
      for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
        const int w = adjacency.neighbors[i];
        if (ring[w] < 0) {
          ring[w] = r;
          next.push_back(w);
        }
      }
    }
    frontier = std::move(next);
  }
  return ring;
}

}  // namespace tryon::fitting

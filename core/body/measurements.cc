#include "core/body/measurements.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <unordered_map>
#include <utility>

#include <Eigen/Dense>

#include "absl/strings/str_cat.h"
#include "core/status_macros.h"

namespace tryon::body {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Eigen::Vector3d Row(const mesh::Positions& p, int v) { return p.row(v).transpose(); }

// Unit directions spread evenly over the sphere (a Fibonacci lattice).
const std::vector<Eigen::Vector3d>& SphereDirections() {
  static const std::vector<Eigen::Vector3d> directions = [] {
    constexpr int kCount = 48;
    std::vector<Eigen::Vector3d> d;
    const double golden = M_PI * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < kCount; ++i) {
      const double y = 1.0 - 2.0 * (i + 0.5) / kCount;
      const double r = std::sqrt(std::max(0.0, 1.0 - y * y));
      const double phi = golden * i;
      d.emplace_back(r * std::cos(phi), y, r * std::sin(phi));
    }
    return d;
  }();
  return directions;
}

// Moller-Trumbore: distance along `dir` to the triangle, or +inf; (u, v) barycentric of p1, p2.
double RayTriangle(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                   const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& p2,
                   double& u, double& v) {
  const Eigen::Vector3d e1 = p1 - p0;
  const Eigen::Vector3d e2 = p2 - p0;
  const Eigen::Vector3d h = dir.cross(e2);
  const double det = e1.dot(h);
  if (std::abs(det) < 1e-12) return kInf;
  const double inv = 1.0 / det;
  const Eigen::Vector3d s = origin - p0;
  u = inv * s.dot(h);
  if (u < 0.0 || u > 1.0) return kInf;
  const Eigen::Vector3d q = s.cross(e1);
  v = inv * dir.dot(q);
  if (v < 0.0 || u + v > 1.0) return kInf;
  const double t = inv * e2.dot(q);
  return t > 1e-9 ? t : kInf;
}

// A point given as weighted sums of vertices: (weights per term, 3-D position of each term).
struct WeightedSample {
  std::vector<std::pair<int, double>> vertices;  // sums to 1
  Eigen::Vector3d position;
  double distance;
};

// The affine combination of `samples` reproducing `point` with the least sum_k w_k^2 d_k.
// false when the samples span less than 3-D.
bool AffineCombination(const std::vector<WeightedSample>& samples, const Eigen::Vector3d& point,
                       VertexPoint& out) {
  if (samples.size() < 4) return false;
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  double scale = 0.0;
  for (const WeightedSample& s : samples) scale = std::max(scale, (s.position - point).norm());
  if (scale <= 0.0) return false;
  // Work in coordinates relative to the point and scaled to ~1 for conditioning.
  std::vector<Eigen::Vector4d> rows;
  rows.reserve(samples.size());
  for (const WeightedSample& s : samples) {
    Eigen::Vector4d a;
    a << 1.0, (s.position - point) / scale;
    rows.push_back(a);
    m += a * a.transpose() / std::max(s.distance, 1e-6);
  }
  Eigen::JacobiSVD<Eigen::Matrix4d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector4d sv = svd.singularValues();
  if (sv(3) <= 1e-9 * sv(0)) return false;
  const Eigen::Vector4d b(1.0, 0.0, 0.0, 0.0);
  const Eigen::Vector4d lambda = svd.solve(b);
  std::unordered_map<int, double> acc;
  for (size_t k = 0; k < samples.size(); ++k) {
    const double w = rows[k].dot(lambda) / std::max(samples[k].distance, 1e-6);
    for (const auto& [vertex, weight] : samples[k].vertices) acc[vertex] += w * weight;
  }
  out.terms.assign(acc.begin(), acc.end());
  std::sort(out.terms.begin(), out.terms.end());
  out.offset.setZero();
  return true;
}

// The cut of some triangles by a plane: points on the crossing edges, grouped into connected
// pieces (closed loops, or open chains where the triangle set ends) and ordered along each piece.
struct PlaneCut {
  std::vector<EdgePoint> points;
  std::vector<Eigen::Vector3d> positions;
  std::vector<int> piece;  // per point
  int num_pieces = 0;
  int open_ends = 0;               // points with one neighbour: 0 when every piece is a closed loop
  std::vector<char> piece_closed;  // per piece
};

uint64_t EdgeKey(int a, int b) {
  if (a > b) std::swap(a, b);
  return (static_cast<uint64_t>(static_cast<uint32_t>(a)) << 32) | static_cast<uint32_t>(b);
}

PlaneCut CutTriangles(const mesh::Positions& positions, const mesh::Triangles& faces,
                      const std::vector<int>& triangles, const Eigen::Vector3d& center,
                      const Eigen::Vector3d& normal) {
  PlaneCut cut;
  std::unordered_map<uint64_t, int> point_of_edge;
  std::vector<std::array<int, 2>> neighbours;
  auto edge_point = [&](int a, int b, double da, double db) {
    if (a > b) {
      std::swap(a, b);
      std::swap(da, db);
    }
    const auto [it, inserted] =
        point_of_edge.emplace(EdgeKey(a, b), static_cast<int>(cut.points.size()));
    if (inserted) {
      const double lambda = da / (da - db);
      cut.points.push_back({a, b, lambda});
      cut.positions.push_back((1.0 - lambda) * Row(positions, a) + lambda * Row(positions, b));
      neighbours.push_back({-1, -1});
    }
    return it->second;
  };
  auto link = [&](int p, int q) {
    for (int* slot : {&neighbours[p][0], &neighbours[p][1]}) {
      if (*slot == q) return;
      if (*slot < 0) {
        *slot = q;
        return;
      }
    }
  };
  for (int f : triangles) {
    std::array<int, 3> v = {faces(f, 0), faces(f, 1), faces(f, 2)};
    std::array<double, 3> d;
    for (int k = 0; k < 3; ++k) d[k] = normal.dot(Row(positions, v[k]) - center);
    std::array<int, 2> crossing;
    int count = 0;
    for (int k = 0; k < 3; ++k) {
      const int a = k, b = (k + 1) % 3;
      if ((d[a] >= 0.0) != (d[b] >= 0.0)) crossing[count++] = edge_point(v[a], v[b], d[a], d[b]);
    }
    if (count == 2) {
      link(crossing[0], crossing[1]);
      link(crossing[1], crossing[0]);
    }
  }
  // Order the points along their pieces: open chains from an end, then the closed loops.
  const int n = static_cast<int>(cut.points.size());
  std::vector<int> order;
  order.reserve(n);
  std::vector<int> piece(n, -1);
  auto walk = [&](int start) {
    int current = start;
    while (current >= 0) {
      piece[current] = cut.num_pieces;
      order.push_back(current);
      int next = -1;
      for (int q : neighbours[current]) {
        if (q >= 0 && piece[q] < 0) {
          next = q;
          break;
        }
      }
      current = next;
    }
    ++cut.num_pieces;
  };
  for (int p = 0; p < n; ++p) {
    if (neighbours[p][1] < 0) ++cut.open_ends;
    if (neighbours[p][1] < 0 && piece[p] < 0) {
      walk(p);
      cut.piece_closed.push_back(0);
    }
  }
  for (int p = 0; p < n; ++p) {
    if (piece[p] < 0) {
      walk(p);
      cut.piece_closed.push_back(1);
    }
  }
  PlaneCut ordered;
  ordered.num_pieces = cut.num_pieces;
  ordered.open_ends = cut.open_ends;
  ordered.piece_closed = cut.piece_closed;
  for (int p : order) {
    ordered.points.push_back(cut.points[p]);
    ordered.positions.push_back(cut.positions[p]);
    ordered.piece.push_back(piece[p]);
  }
  return ordered;
}

// An orthonormal basis (u, v) of the plane with normal n.
std::pair<Eigen::Vector3d, Eigen::Vector3d> PlaneBasis(const Eigen::Vector3d& n) {
  const Eigen::Vector3d helper =
      std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d u = n.cross(helper).normalized();
  return {u, n.cross(u)};
}

bool InsideHull(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& q) {
  if (hull.size() < 3) return false;
  for (size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d& a = hull[i];
    const Eigen::Vector2d& b = hull[(i + 1) % hull.size()];
    if ((b.x() - a.x()) * (q.y() - a.y()) - (b.y() - a.y()) * (q.x() - a.x()) < 0.0) return false;
  }
  return true;
}

// The closed piece of `cut` whose convex hull contains c (in the plane (c, n)), the largest such
// when several do; -1 when none does. The tape is laid round that loop alone: a plane across a
// limb may cut the same part elsewhere too (a heel, a hand), which a hull over every cut point
// would swallow.
int SurroundingPiece(const PlaneCut& cut, const Eigen::Vector3d& c, const Eigen::Vector3d& n) {
  const auto [u, v] = PlaneBasis(n);
  int best = -1;
  double best_girth = 0.0;
  for (int piece = 0; piece < cut.num_pieces; ++piece) {
    if (!cut.piece_closed[piece]) continue;
    std::vector<Eigen::Vector2d> flat;
    for (size_t i = 0; i < cut.points.size(); ++i) {
      if (cut.piece[i] != piece) continue;
      flat.emplace_back(u.dot(cut.positions[i] - c), v.dot(cut.positions[i] - c));
    }
    std::vector<Eigen::Vector2d> hull;
    const double girth = ConvexHullPerimeter(flat, &hull);
    if (!InsideHull(hull, Eigen::Vector2d::Zero())) continue;
    if (best < 0 || girth > best_girth) {
      best = piece;
      best_girth = girth;
    }
  }
  return best;
}

double HullGirth(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& center,
                 const Eigen::Vector3d& normal, std::vector<Eigen::Vector3d>* hull3 = nullptr) {
  const auto [u, v] = PlaneBasis(normal);
  std::vector<Eigen::Vector2d> flat;
  flat.reserve(points.size());
  for (const Eigen::Vector3d& p : points) flat.emplace_back(u.dot(p - center), v.dot(p - center));
  std::vector<Eigen::Vector2d> hull;
  const double girth = ConvexHullPerimeter(std::move(flat), hull3 != nullptr ? &hull : nullptr);
  if (hull3 != nullptr) {
    hull3->clear();
    for (const Eigen::Vector2d& h : hull) hull3->push_back(center + h.x() * u + h.y() * v);
  }
  return girth;
}

}  // namespace

Eigen::Vector3d VertexPoint::Evaluate(const mesh::Positions& positions) const {
  Eigen::Vector3d p = offset;
  for (const auto& [vertex, weight] : terms) p += weight * Row(positions, vertex);
  return p;
}

VertexPoint BindPointToSurface(const mesh::Positions& positions, const mesh::Triangles& faces,
                               const Eigen::Vector3d& point) {
  VertexPoint result;
  const int num_vertices = static_cast<int>(positions.rows());
  if (num_vertices == 0) {
    result.offset = point;
    return result;
  }
  std::vector<std::pair<double, int>> by_distance(num_vertices);
  for (int v = 0; v < num_vertices; ++v) by_distance[v] = {(Row(positions, v) - point).norm(), v};
  // Faces by the least distance any of their points can have from `point`: scanning them in
  // that order, a ray's search ends once no unseen face can be nearer than its best hit.
  struct Candidate {
    double lower_bound;
    int face;
  };
  // Rays go at most this far (beyond, a hit is not near enough to hold the point).
  const double nearest =
      std::min_element(by_distance.begin(), by_distance.end(), [](const auto& x, const auto& y) {
        return x.first < y.first;
      })->first;
  const double reach = 4.0 * nearest + 50.0;
  std::vector<Candidate> candidates;
  for (int f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3d a = Row(positions, faces(f, 0));
    const Eigen::Vector3d b = Row(positions, faces(f, 1));
    const Eigen::Vector3d c = Row(positions, faces(f, 2));
    const Eigen::Vector3d centroid = (a + b + c) / 3.0;
    const double r =
        std::max({(a - centroid).norm(), (b - centroid).norm(), (c - centroid).norm()});
    const double lower_bound = (centroid - point).norm() - r;
    if (lower_bound <= reach) candidates.push_back({lower_bound, f});
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& x, const Candidate& y) { return x.lower_bound < y.lower_bound; });
  const std::vector<Eigen::Vector3d>& directions = SphereDirections();
  const int num_rays = static_cast<int>(directions.size());
  std::vector<double> best(num_rays, reach), best_u(num_rays, 0.0), best_v(num_rays, 0.0);
  std::vector<int> best_face(num_rays, -1);
  double worst_best = reach;  // the largest best hit distance over the rays
  for (const Candidate& candidate : candidates) {
    if (candidate.lower_bound > worst_best) break;
    const int f = candidate.face;
    const Eigen::Vector3d a = Row(positions, faces(f, 0));
    const Eigen::Vector3d b = Row(positions, faces(f, 1));
    const Eigen::Vector3d c = Row(positions, faces(f, 2));
    // The cone from `point` round the triangle: only rays inside it can hit.
    const Eigen::Vector3d centroid = (a + b + c) / 3.0;
    const double distance = (centroid - point).norm();
    if (distance <= 0.0) continue;
    const Eigen::Vector3d axis = (centroid - point) / distance;
    double cos_cone = 1.0;
    for (const Eigen::Vector3d* q : {&a, &b, &c}) {
      const Eigen::Vector3d d = *q - point;
      const double n = d.norm();
      cos_cone = std::min(cos_cone, n > 0.0 ? axis.dot(d) / n : -1.0);
    }
    cos_cone -= 1e-9;
    bool improved = false;
    for (int k = 0; k < num_rays; ++k) {
      if (directions[k].dot(axis) < cos_cone) continue;
      double u = 0.0, v = 0.0;
      const double t = RayTriangle(point, directions[k], a, b, c, u, v);
      if (t < best[k]) {
        best[k] = t;
        best_u[k] = u;
        best_v[k] = v;
        best_face[k] = f;
        improved = true;
      }
    }
    if (improved) worst_best = *std::max_element(best.begin(), best.end());
  }
  std::vector<WeightedSample> samples;
  for (int k = 0; k < num_rays; ++k) {
    if (best_face[k] < 0) continue;
    const int f = best_face[k];
    WeightedSample s;
    s.vertices = {{faces(f, 0), 1.0 - best_u[k] - best_v[k]},
                  {faces(f, 1), best_u[k]},
                  {faces(f, 2), best_v[k]}};
    s.position = point + best[k] * directions[k];
    s.distance = best[k];
    samples.push_back(std::move(s));
  }
  if (!AffineCombination(samples, point, result)) {
    // Fallback: the nearest vertices.
    const size_t k = std::min<size_t>(12, by_distance.size());
    std::partial_sort(by_distance.begin(), by_distance.begin() + k, by_distance.end());
    samples.clear();
    for (size_t i = 0; i < k; ++i) {
      samples.push_back({{{by_distance[i].second, 1.0}},
                         Row(positions, by_distance[i].second),
                         by_distance[i].first});
    }
    if (!AffineCombination(samples, point, result)) {
      result.terms = {{by_distance[0].second, 1.0}};
    }
  }
  // Absorb the rounding (or the fallback's) residual so the template value is exact.
  result.offset.setZero();
  result.offset = point - result.Evaluate(positions);
  return result;
}

const std::string& BodyPartName(BodyPart part) {
  static const std::array<std::string, kNumBodyParts> names = {
      "torso", "head", "left arm", "right arm", "left leg", "right leg"};
  return names[static_cast<int>(part)];
}

const std::string& MeasurementKindName(MeasurementKind kind) {
  static const std::array<std::string, 4> names = {"girth", "height", "length", "derived"};
  return names[static_cast<int>(kind)];
}

absl::StatusOr<std::vector<BodyPart>> ClassifyBodyParts(const BodyTemplate& body) {
  const Skeleton& skeleton = body.skeleton;
  const std::array<std::pair<const char*, BodyPart>, 5> roots = {{
      {"neck01", BodyPart::kHead},
      {"shoulder01.L", BodyPart::kLeftArm},
      {"shoulder01.R", BodyPart::kRightArm},
      {"upperleg01.L", BodyPart::kLeftLeg},
      {"upperleg01.R", BodyPart::kRightLeg},
  }};
  std::vector<BodyPart> bone_part(skeleton.num_bones(), BodyPart::kTorso);
  for (const auto& [name, part] : roots) {
    const int root = skeleton.FindBone(name);
    if (root < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("template '", body.mesh.name, "': no bone '", name, "' to find body parts"));
    }
    for (int b = 0; b < skeleton.num_bones(); ++b) {
      if (skeleton.IsDescendant(b, root)) bone_part[b] = part;
    }
  }
  const int num_vertices = body.mesh.num_vertices();
  if (body.weights.num_vertices() != num_vertices) {
    return absl::InvalidArgumentError(
        absl::StrCat("template '", body.mesh.name, "': skin weights have ",
                     body.weights.num_vertices(), " rows for ", num_vertices, " vertices"));
  }
  std::vector<BodyPart> parts(num_vertices, BodyPart::kTorso);
  for (int v = 0; v < num_vertices; ++v) {
    std::array<double, kNumBodyParts> sum{};
    for (int k = 0; k < body.weights.max_influences(); ++k) {
      const int bone = body.weights.bones(v, k);
      if (bone < 0 || bone >= skeleton.num_bones()) continue;
      sum[static_cast<int>(bone_part[bone])] += body.weights.weights(v, k);
    }
    parts[v] = static_cast<BodyPart>(std::max_element(sum.begin(), sum.end()) - sum.begin());
  }
  return parts;
}

int MeasurementSet::Find(std::string_view name) const {
  for (size_t i = 0; i < definitions.size(); ++i) {
    if (definitions[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

bool MeasurementSet::IsGirthHeight(std::string_view name) const {
  return std::any_of(definitions.begin(), definitions.end(), [&](const MeasurementDefinition& d) {
    return !d.height_measurement.empty() && d.height_measurement == name;
  });
}

int MeasurementSet::Landmark(std::string_view name) const {
  for (const auto& [landmark, vertex] : landmarks) {
    if (landmark == name) return vertex;
  }
  return -1;
}

namespace {

// The plane of a girth on `positions`: through the ring's centroid; horizontal, or the ring's
// least-squares plane.
void GirthPlane(const mesh::Positions& positions, const GirthInstance& girth,
                Eigen::Vector3d& center, Eigen::Vector3d& normal) {
  center = girth.center.Evaluate(positions);
  if (girth.horizontal || girth.ring.size() < 3) {
    normal = Eigen::Vector3d::UnitY();
    return;
  }
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const EdgePoint& e : girth.ring) {
    const Eigen::Vector3d d = e.Evaluate(positions) - center;
    covariance += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);
  normal = eigen.eigenvectors().col(0);
  if (normal.dot(girth.template_normal) < 0.0) normal = -normal;
}

}  // namespace

namespace {

// The girth of `girth`'s parts in the plane (section.center, section.normal), round the centre.
// With `round_all_pieces`, a plane where no loop surrounds the centre (a hip girth asked at the
// crotch's height meets two legs) takes the tape round all of them, as a tailor's would.
absl::StatusOr<CrossSection> CutGirth(const mesh::Positions& positions, const MeasurementSet& set,
                                      const GirthInstance& girth, CrossSection section,
                                      bool round_all_pieces) {
  const PlaneCut cut =
      CutTriangles(positions, set.faces, girth.triangles, section.center, section.normal);
  const int piece = SurroundingPiece(cut, section.center, section.normal);
  if (piece < 0 && !round_all_pieces) {
    return absl::InvalidArgumentError(
        absl::StrCat("the girth plane has no closed cross-section round the ring's centre (",
                     cut.points.size(), " cut points in ", cut.num_pieces, " pieces)"));
  }
  if (cut.points.size() < 3) {
    return absl::InvalidArgumentError(
        absl::StrCat("the girth plane misses the body (", cut.points.size(), " cut points)"));
  }
  std::vector<Eigen::Vector3d> loop;
  for (size_t i = 0; i < cut.points.size(); ++i) {
    if (piece >= 0 && cut.piece[i] != piece) continue;
    section.points.push_back(cut.points[i]);
    loop.push_back(cut.positions[i]);
  }
  section.girth = HullGirth(loop, section.center, section.normal, &section.hull);
  return section;
}

absl::Status CheckBody(const mesh::Positions& positions, const MeasurementSet& set) {
  if (positions.rows() != set.num_vertices) {
    return absl::InvalidArgumentError(
        absl::StrCat("body has ", positions.rows(), " vertices, the measurements of template '",
                     set.template_name, "' expect ", set.num_vertices));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<CrossSection> MeasureGirth(const mesh::Positions& positions,
                                          const MeasurementSet& set, const GirthInstance& girth) {
  RETURN_IF_ERROR(CheckBody(positions, set));
  CrossSection section;
  GirthPlane(positions, girth, section.center, section.normal);
  return CutGirth(positions, set, girth, std::move(section), false);
}

absl::StatusOr<CrossSection> MeasureGirthAtHeight(const mesh::Positions& positions,
                                                  const MeasurementSet& set,
                                                  const GirthInstance& girth, double y) {
  RETURN_IF_ERROR(CheckBody(positions, set));
  if (!std::isfinite(y)) return absl::InvalidArgumentError("the girth height is not finite");
  CrossSection section;
  GirthPlane(positions, girth, section.center, section.normal);
  section.center.y() = y;
  section.normal = Eigen::Vector3d::UnitY();
  return CutGirth(positions, set, girth, std::move(section), true);
}

absl::StatusOr<MeasurementInstances> MeasureInstances(const mesh::Positions& positions,
                                                      const MeasurementSet& set) {
  if (positions.rows() != set.num_vertices) {
    return absl::InvalidArgumentError(
        absl::StrCat("body has ", positions.rows(), " vertices, the measurements of template '",
                     set.template_name, "' expect ", set.num_vertices));
  }
  if (!positions.allFinite()) {
    return absl::InvalidArgumentError("body positions are not all finite");
  }
  const double floor = positions.col(1).minCoeff();
  const double top = positions.col(1).maxCoeff();
  MeasurementInstances values(set.definitions.size());
  for (size_t i = 0; i < set.definitions.size(); ++i) {
    const MeasurementDefinition& d = set.definitions[i];
    switch (d.kind) {
      case MeasurementKind::kGirth:
        for (const GirthInstance& girth : d.girths) {
          ASSIGN_OR_RETURN(const CrossSection section, MeasureGirth(positions, set, girth));
          values[i].push_back(section.girth);
        }
        break;
      case MeasurementKind::kHeight:
        for (const LengthInstance& length : d.lengths) {
          // An empty `from` is the top of the body (stature).
          values[i].push_back((length.from.empty() ? top : length.from.Evaluate(positions).y()) -
                              floor);
        }
        break;
      case MeasurementKind::kLength:
        for (const LengthInstance& length : d.lengths) {
          values[i].push_back(
              (length.to.Evaluate(positions) - length.from.Evaluate(positions)).norm());
        }
        break;
      case MeasurementKind::kDerived:
        break;
    }
  }
  auto mean = [](const std::vector<double>& v) {
    return v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  };
  for (size_t i = 0; i < set.definitions.size(); ++i) {
    const MeasurementDefinition& d = set.definitions[i];
    if (d.kind != MeasurementKind::kDerived) continue;
    const int a = set.Find(d.minuend), b = set.Find(d.subtrahend);
    if (a < 0 || b < 0) {
      return absl::InternalError(absl::StrCat("measurement '", d.name, "' is derived from '",
                                              d.minuend, "' and '", d.subtrahend,
                                              "', which the set lacks"));
    }
    values[i] = {mean(values[a]) - mean(values[b])};
  }
  return values;
}

absl::StatusOr<MeasurementMap> MeasureBody(const mesh::Positions& positions,
                                           const MeasurementSet& set) {
  ASSIGN_OR_RETURN(const MeasurementInstances values, MeasureInstances(positions, set));
  MeasurementMap result;
  for (size_t i = 0; i < set.definitions.size(); ++i) {
    const std::vector<double>& v = values[i];
    result[set.definitions[i].name] =
        v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  }
  return result;
}

namespace {

// MakeHuman's base body is 1666 mm tall; search windows below scale with the template's height.
constexpr double kReferenceHeight = 1666.0;

struct Context {
  const BodyTemplate& body;
  const mesh::Positions& positions;
  const mesh::Triangles& faces;
  std::vector<BodyPart> parts;
  std::vector<BodyPart> face_part;  // per triangle: the part of two or three of its vertices
  double floor = 0.0, top = 0.0, height = 0.0;
  double k = 1.0;  // height / kReferenceHeight

  Eigen::Vector3d P(int v) const { return Row(positions, v); }
  absl::Status Error(std::string_view what) const {
    return absl::InvalidArgumentError(
        absl::StrCat("template '", body.mesh.name, "': ", std::string(what)));
  }
};

absl::StatusOr<const Bone*> FindBone(const Context& ctx, const std::string& name) {
  const int b = ctx.body.skeleton.FindBone(name);
  if (b < 0) {
    return ctx.Error(absl::StrCat("no bone '", name, "' (a MakeHuman skeleton is needed)"));
  }
  return &ctx.body.skeleton.bone(b);
}

std::vector<int> TrianglesOf(const Context& ctx, const std::vector<BodyPart>& parts) {
  std::vector<int> result;
  for (int f = 0; f < ctx.faces.rows(); ++f) {
    if (std::find(parts.begin(), parts.end(), ctx.face_part[f]) != parts.end()) {
      result.push_back(f);
    }
  }
  return result;
}

// The section of some body parts by an axis-aligned plane (coordinate `axis` = offset): the
// extreme value of one coordinate where another has a given value (e.g. the front of the torso,
// largest z, at a height y on the midline plane x = 0).
class Profile {
 public:
  Profile(const Context& ctx, int axis, double offset, const std::vector<BodyPart>& parts) {
    Eigen::Vector3d center = Eigen::Vector3d::Zero(), normal = Eigen::Vector3d::Zero();
    center(axis) = offset;
    normal(axis) = 1.0;
    const PlaneCut cut =
        CutTriangles(ctx.positions, ctx.faces, TrianglesOf(ctx, parts), center, normal);
    for (size_t i = 0; i + 1 < cut.points.size(); ++i) {
      if (cut.piece[i] == cut.piece[i + 1]) {
        segments_.emplace_back(cut.positions[i], cut.positions[i + 1]);
      }
    }
    for (int piece = 0; piece < cut.num_pieces; ++piece) {
      if (!cut.piece_closed[piece]) continue;
      // Close the loop: its last point back to its first.
      int first = -1, last = -1;
      for (size_t i = 0; i < cut.points.size(); ++i) {
        if (cut.piece[i] != piece) continue;
        if (first < 0) first = static_cast<int>(i);
        last = static_cast<int>(i);
      }
      segments_.emplace_back(cut.positions[last], cut.positions[first]);
    }
  }
  // Largest (or smallest) coordinate `value_axis` of the section where coordinate `at_axis` is
  // `at`; NaN where the section does not reach.
  double Extreme(int at_axis, double at, int value_axis, bool largest) const {
    double best = std::numeric_limits<double>::quiet_NaN();
    for (const auto& [a, b] : segments_) {
      if ((a(at_axis) - at) * (b(at_axis) - at) > 0.0 || a(at_axis) == b(at_axis)) continue;
      const double t = (at - a(at_axis)) / (b(at_axis) - a(at_axis));
      const double value = a(value_axis) + t * (b(value_axis) - a(value_axis));
      if (std::isnan(best) || (largest ? value > best : value < best)) best = value;
    }
    return best;
  }
  // The midline profile's front (largest z) or back at height y.
  double Z(double y, bool front) const { return Extreme(1, y, 2, front); }

 private:
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> segments_;
};

// The vertex nearest to `point` among those `accept` allows, or -1.
template <typename Accept>
int NearestVertex(const Context& ctx, const Eigen::Vector3d& point, Accept accept) {
  int best = -1;
  double best_distance = kInf;
  for (int v = 0; v < ctx.positions.rows(); ++v) {
    if (!accept(v)) continue;
    const double d = (ctx.P(v) - point).squaredNorm();
    if (d < best_distance) {
      best_distance = d;
      best = v;
    }
  }
  return best;
}

// The vertex maximising `score` among those `accept` allows, or -1.
template <typename Accept, typename Score>
int ArgMax(const Context& ctx, Accept accept, Score score) {
  int best = -1;
  double best_score = -kInf;
  for (int v = 0; v < ctx.positions.rows(); ++v) {
    if (!accept(v)) continue;
    const double s = score(v);
    if (s > best_score) {
      best_score = s;
      best = v;
    }
  }
  return best;
}

// The closed loop of the section of `parts` by the plane (c, n) that surrounds c (the largest
// such loop). Returns the loop's points and girth; false when no closed loop surrounds c.
struct Loop {
  std::vector<EdgePoint> points;
  std::vector<Eigen::Vector3d> positions;
  double girth = 0.0;
};
bool SurroundingLoop(const Context& ctx, const std::vector<int>& triangles,
                     const Eigen::Vector3d& c, const Eigen::Vector3d& n, Loop& loop) {
  const PlaneCut cut = CutTriangles(ctx.positions, ctx.faces, triangles, c, n);
  const int piece = SurroundingPiece(cut, c, n);
  if (piece < 0) return false;
  loop = Loop();
  for (size_t i = 0; i < cut.points.size(); ++i) {
    if (cut.piece[i] != piece) continue;
    loop.points.push_back(cut.points[i]);
    loop.positions.push_back(cut.positions[i]);
  }
  loop.girth = HullGirth(loop.positions, c, n);
  return true;
}

// A girth instance from the template's loop round c in the plane (c, n).
absl::StatusOr<GirthInstance> MakeGirth(const Context& ctx, std::string_view what, std::string side,
                                        const Eigen::Vector3d& c, const Eigen::Vector3d& n,
                                        bool horizontal, std::vector<BodyPart> parts) {
  const std::vector<int> triangles = TrianglesOf(ctx, parts);
  Loop loop;
  if (!SurroundingLoop(ctx, triangles, c, n, loop)) {
    return ctx.Error(absl::StrCat("the ", std::string(what), " plane through (", c.x(), ", ", c.y(),
                                  ", ", c.z(), ") has no closed cross-section around that point"));
  }
  GirthInstance girth;
  girth.side = std::move(side);
  girth.ring = loop.points;
  girth.horizontal = horizontal;
  girth.template_normal = n.normalized();
  girth.parts = parts;
  std::map<int, double> center;
  const double w = 1.0 / static_cast<double>(loop.points.size());
  for (const EdgePoint& e : loop.points) {
    center[e.v0] += w * (1.0 - e.lambda);
    center[e.v1] += w * e.lambda;
  }
  girth.center.terms.assign(center.begin(), center.end());
  // Every triangle of the parts: on any body the plane cuts them all and the loop round the
  // ring's centre is measured (SurroundingPiece), so a ring that moves or tilts with the body
  // is never cut short by a patch that stayed where the template had it.
  girth.triangles = triangles;
  return girth;
}

// Girths along a limb axis a -> b: the plane across the axis at a + s (b - a).
absl::StatusOr<GirthInstance> LimbGirth(const Context& ctx, std::string_view what, std::string side,
                                        const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                        double s, BodyPart part) {
  return MakeGirth(ctx, what, std::move(side), a + s * (b - a), (b - a).normalized(), false,
                   {part});
}

// The s in [s0, s1] (steps of 0.01) where the limb girth is largest (sign +1) or smallest (-1).
double ExtremeLimbGirth(const Context& ctx, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                        double s0, double s1, double sign, BodyPart part) {
  const std::vector<int> triangles = TrianglesOf(ctx, {part});
  double best_s = 0.5 * (s0 + s1), best = -kInf;
  for (double s = s0; s <= s1 + 1e-9; s += 0.01) {
    Loop loop;
    if (!SurroundingLoop(ctx, triangles, a + s * (b - a), (b - a).normalized(), loop)) continue;
    if (sign * loop.girth > best) {
      best = sign * loop.girth;
      best_s = s;
    }
  }
  return best_s;
}

VertexPoint AtVertex(int v) {
  VertexPoint p;
  p.terms = {{v, 1.0}};
  return p;
}

}  // namespace

absl::StatusOr<MeasurementSet> DefineMeasurements(const BodyTemplate& body) {
  RETURN_IF_ERROR(ValidateBodyTemplate(body, 1e-3));
  ASSIGN_OR_RETURN(std::vector<BodyPart> parts, ClassifyBodyParts(body));
  Context ctx{body, body.mesh.positions, body.mesh.faces, std::move(parts), {}};
  if (ctx.positions.rows() == 0 || ctx.faces.rows() == 0) return ctx.Error("the mesh is empty");
  ctx.face_part.resize(ctx.faces.rows());
  for (int f = 0; f < ctx.faces.rows(); ++f) {
    const BodyPart a = ctx.parts[ctx.faces(f, 0)], b = ctx.parts[ctx.faces(f, 1)],
                   c = ctx.parts[ctx.faces(f, 2)];
    ctx.face_part[f] = (b == c) ? b : a;
  }
  ctx.floor = ctx.positions.col(1).minCoeff();
  ctx.top = ctx.positions.col(1).maxCoeff();
  ctx.height = ctx.top - ctx.floor;
  ctx.k = ctx.height / kReferenceHeight;
  const double k = ctx.k;
  if (ctx.height <= 0.0) return ctx.Error("the body has no height");

  MeasurementSet set;
  set.template_name = body.mesh.name;
  set.num_vertices = body.mesh.num_vertices();
  set.faces = body.mesh.faces;
  set.parts = ctx.parts;
  auto landmark = [&](std::string name, int v) -> absl::Status {
    if (v < 0) return ctx.Error(absl::StrCat("cannot find the landmark '", name, "'"));
    set.landmarks.emplace_back(std::move(name), v);
    return absl::OkStatus();
  };
  const double midline = 0.002 * ctx.height;  // |x| below this is the body's midline

  // --- Torso landmarks.
  const int crotch = ArgMax(
      ctx, [&](int v) { return std::abs(ctx.P(v).x()) < midline; },
      [&](int v) { return -ctx.P(v).y(); });
  RETURN_IF_ERROR(landmark("crotch", crotch));
  const double crotch_y = ctx.P(crotch).y();
  const int bust = ArgMax(
      ctx,
      [&](int v) {
        const Eigen::Vector3d p = ctx.P(v);
        return ctx.parts[v] == BodyPart::kTorso && p.x() > 0.03 * ctx.height &&
               p.x() < 0.12 * ctx.height && p.y() > crotch_y + 0.2 * ctx.height &&
               p.y() < crotch_y + 0.45 * ctx.height;
      },
      [&](int v) { return ctx.P(v).z(); });
  RETURN_IF_ERROR(landmark("bust.L", bust));
  const double bust_y = ctx.P(bust).y();
  double underbust_y = bust_y - 0.025 * ctx.height;
  {
    const Profile profile(ctx, 0, ctx.P(bust).x(), {BodyPart::kTorso});
    const double y0 = bust_y - 0.06 * ctx.height, y1 = bust_y - 0.01 * ctx.height;
    double best = kInf, best_y = y0;
    for (double y = y0; y <= y1; y += 1.0 * k) {
      const double z = profile.Z(y, true);
      if (!std::isnan(z) && z < best) {
        best = z;
        best_y = y;
      }
    }
    if (best_y > y0 + 2.0 * k) underbust_y = best_y;
  }
  const Profile midline_profile(
      ctx, 0, 0.0, {BodyPart::kTorso, BodyPart::kHead, BodyPart::kLeftLeg, BodyPart::kRightLeg});
  double navel_y = 0.0;
  {
    const double h = 0.012 * ctx.height;
    double best = -kInf;
    for (double y = crotch_y + 0.1 * ctx.height; y <= underbust_y - 0.05 * ctx.height;
         y += 1.0 * k) {
      const double z = midline_profile.Z(y, true);
      const double za = midline_profile.Z(y + h, true), zb = midline_profile.Z(y - h, true);
      if (std::isnan(z) || std::isnan(za) || std::isnan(zb)) continue;
      const double depth = 0.5 * (za + zb) - z;
      if (depth > best) {
        best = depth;
        navel_y = y;
      }
    }
    if (best == -kInf) return ctx.Error("cannot find the navel on the front midline");
  }
  const double navel_z = midline_profile.Z(navel_y, true);
  RETURN_IF_ERROR(
      landmark("navel", NearestVertex(ctx, Eigen::Vector3d(0.0, navel_y, navel_z),
                                      [&](int v) { return std::abs(ctx.P(v).x()) < midline; })));
  const int buttock = ArgMax(
      ctx,
      [&](int v) {
        const Eigen::Vector3d p = ctx.P(v);
        const BodyPart part = ctx.parts[v];
        return (part == BodyPart::kTorso || part == BodyPart::kLeftLeg ||
                part == BodyPart::kRightLeg) &&
               p.y() > crotch_y && p.y() < navel_y;
      },
      [&](int v) { return -ctx.P(v).z(); });
  RETURN_IF_ERROR(landmark("buttock", buttock));
  const double buttock_y = ctx.P(buttock).y();

  ASSIGN_OR_RETURN(const Bone* neck01, FindBone(ctx, "neck01"));
  const Eigen::Vector3d neck_base = neck01->head;
  const int cervicale = NearestVertex(ctx, neck_base, [&](int v) {
    return std::abs(ctx.P(v).x()) < midline && ctx.P(v).z() < neck_base.z() &&
           std::abs(ctx.P(v).y() - neck_base.y()) < 0.01 * ctx.height;
  });
  RETURN_IF_ERROR(landmark("cervicale", cervicale));

  // Neck plane: through the front neck midpoint (halfway between the jugular notch and the
  // chin) and the deepest point of the nape, across the sagittal plane.
  Eigen::Vector3d neck_front, neck_back;
  {
    const double cy = ctx.P(cervicale).y();
    double notch_y = cy, notch_z = kInf;
    for (double y = cy - 0.06 * ctx.height; y <= cy + 0.01 * ctx.height; y += 0.5 * k) {
      const double z = midline_profile.Z(y, true);
      if (!std::isnan(z) && z < notch_z) {
        notch_z = z;
        notch_y = y;
      }
    }
    if (notch_z == kInf) return ctx.Error("cannot find the jugular notch on the front midline");
    double chin_y = notch_y;
    for (double y = notch_y; y <= notch_y + 0.08 * ctx.height; y += 0.5 * k) {
      const double z = midline_profile.Z(y, true);
      chin_y = y;
      if (!std::isnan(z) && z > notch_z + 0.012 * ctx.height) break;
    }
    const double front_y = 0.5 * (notch_y + chin_y);
    neck_front = Eigen::Vector3d(0.0, front_y, midline_profile.Z(front_y, true));
    double nape_y = cy, nape_z = -kInf;
    for (double y = cy - 0.01 * ctx.height; y <= cy + 0.05 * ctx.height; y += 0.5 * k) {
      const double z = midline_profile.Z(y, false);
      if (!std::isnan(z) && z > nape_z) {
        nape_z = z;
        nape_y = y;
      }
    }
    neck_back = Eigen::Vector3d(0.0, nape_y, nape_z);
    if (!neck_front.allFinite() || !neck_back.allFinite()) {
      return ctx.Error("cannot find the neck's front and back on the midline");
    }
  }

  // --- Limb joints and landmarks, per side (sign +1 = left = +x in MakeHuman's frame).
  struct SideLandmarks {
    std::string side, suffix;
    double sign = 1.0;
    BodyPart arm, leg;
    Eigen::Vector3d hip, knee, ankle, shoulder, elbow, wrist, thumb;
    int tibiale = -1, malleolus = -1, acromion = -1, olecranon = -1, radiale = -1, stylion = -1;
  };
  std::vector<SideLandmarks> sides(2);
  sides[0].side = "left";
  sides[0].suffix = ".L";
  sides[0].sign = 1.0;
  sides[0].arm = BodyPart::kLeftArm;
  sides[0].leg = BodyPart::kLeftLeg;
  sides[1].side = "right";
  sides[1].suffix = ".R";
  sides[1].sign = -1.0;
  sides[1].arm = BodyPart::kRightArm;
  sides[1].leg = BodyPart::kRightLeg;
  for (SideLandmarks& s : sides) {
    ASSIGN_OR_RETURN(const Bone* upperleg01, FindBone(ctx, "upperleg01" + s.suffix));
    ASSIGN_OR_RETURN(const Bone* upperleg02, FindBone(ctx, "upperleg02" + s.suffix));
    ASSIGN_OR_RETURN(const Bone* lowerleg02, FindBone(ctx, "lowerleg02" + s.suffix));
    ASSIGN_OR_RETURN(const Bone* upperarm01, FindBone(ctx, "upperarm01" + s.suffix));
    ASSIGN_OR_RETURN(const Bone* upperarm02, FindBone(ctx, "upperarm02" + s.suffix));
    ASSIGN_OR_RETURN(const Bone* lowerarm02, FindBone(ctx, "lowerarm02" + s.suffix));
    ASSIGN_OR_RETURN(const Bone* thumb, FindBone(ctx, "finger1-1" + s.suffix));
    s.hip = upperleg01->head;
    s.knee = upperleg02->tail;
    s.ankle = lowerleg02->tail;
    s.shoulder = upperarm01->head;
    s.elbow = upperarm02->tail;
    s.wrist = lowerarm02->tail;
    s.thumb = thumb->head;
    const double sg = s.sign;
    s.tibiale = ArgMax(
        ctx,
        [&](int v) {
          return ctx.parts[v] == s.leg && std::abs(ctx.P(v).y() - s.knee.y()) < 0.006 * ctx.height;
        },
        [&](int v) { return -sg * ctx.P(v).x(); });
    s.malleolus = ArgMax(
        ctx,
        [&](int v) {
          const Eigen::Vector3d p = ctx.P(v);
          return ctx.parts[v] == s.leg && std::abs(p.y() - s.ankle.y()) < 0.007 * ctx.height &&
                 p.z() < s.ankle.z() + 0.006 * ctx.height;
        },
        [&](int v) { return sg * ctx.P(v).x(); });
    {
      // The corner of the shoulder: on the upper contour of the coronal section through the
      // shoulder joint, the point furthest above the chord from the neck side (4% of the height
      // inside the joint) to the arm (6% outside).
      const Profile coronal(ctx, 2, s.shoulder.z(), {s.arm, BodyPart::kTorso});
      const double x0 = s.shoulder.x() - sg * 0.04 * ctx.height;
      const double x1 = s.shoulder.x() + sg * 0.06 * ctx.height;
      const double y0 = coronal.Extreme(0, x0, 1, true), y1 = coronal.Extreme(0, x1, 1, true);
      double best = -kInf;
      Eigen::Vector3d corner = s.shoulder;
      for (double t = 0.0; t <= 1.0; t += 0.005) {
        const double x = x0 + t * (x1 - x0);
        const double y = coronal.Extreme(0, x, 1, true);
        if (std::isnan(y) || std::isnan(y0) || std::isnan(y1)) continue;
        const double above = y - (y0 + t * (y1 - y0));
        if (above > best) {
          best = above;
          corner = Eigen::Vector3d(x, y, s.shoulder.z());
        }
      }
      if (best == -kInf) return ctx.Error("cannot find the shoulder's contour");
      s.acromion = NearestVertex(ctx, corner, [&](int v) {
        return ctx.parts[v] == s.arm || ctx.parts[v] == BodyPart::kTorso;
      });
    }
    const double near_elbow = 0.015 * ctx.height;
    s.olecranon = ArgMax(
        ctx,
        [&](int v) { return ctx.parts[v] == s.arm && (ctx.P(v) - s.elbow).norm() < near_elbow; },
        [&](int v) { return -ctx.P(v).z(); });
    s.radiale = ArgMax(
        ctx,
        [&](int v) { return ctx.parts[v] == s.arm && (ctx.P(v) - s.elbow).norm() < near_elbow; },
        [&](int v) { return sg * ctx.P(v).x(); });
    const Eigen::Vector3d forearm = (s.wrist - s.elbow).normalized();
    Eigen::Vector3d to_thumb = s.thumb - s.wrist;
    to_thumb -= forearm.dot(to_thumb) * forearm;
    to_thumb.normalize();
    s.stylion = ArgMax(
        ctx,
        [&](int v) {
          return ctx.parts[v] == s.arm &&
                 std::abs(forearm.dot(ctx.P(v) - s.wrist)) < 0.009 * ctx.height;
        },
        [&](int v) { return to_thumb.dot(ctx.P(v) - s.wrist); });
    RETURN_IF_ERROR(landmark("tibiale" + s.suffix, s.tibiale));
    RETURN_IF_ERROR(landmark("lateral_malleolus" + s.suffix, s.malleolus));
    RETURN_IF_ERROR(landmark("acromion" + s.suffix, s.acromion));
    RETURN_IF_ERROR(landmark("olecranon" + s.suffix, s.olecranon));
    RETURN_IF_ERROR(landmark("radiale" + s.suffix, s.radiale));
    RETURN_IF_ERROR(landmark("stylion" + s.suffix, s.stylion));
  }

  // --- Definitions.
  auto add = [&](std::string name, std::string label, MeasurementKind kind, std::string ansur,
                 std::string note) -> MeasurementDefinition& {
    MeasurementDefinition d;
    d.name = std::move(name);
    d.label = std::move(label);
    d.kind = kind;
    d.ansur_column = std::move(ansur);
    d.ansur_note = std::move(note);
    set.definitions.push_back(std::move(d));
    return set.definitions.back();
  };
  auto torso_center = [&](double y) {
    const double zf = midline_profile.Z(y, true), zb = midline_profile.Z(y, false);
    return Eigen::Vector3d(0.0, y, 0.5 * (zf + zb));
  };
  const std::vector<BodyPart> torso = {BodyPart::kTorso};
  const std::vector<BodyPart> hips = {BodyPart::kTorso, BodyPart::kLeftLeg, BodyPart::kRightLeg};
  auto horizontal_girth = [&](MeasurementDefinition& d, double y,
                              const std::vector<BodyPart>& parts) -> absl::Status {
    ASSIGN_OR_RETURN(GirthInstance g, MakeGirth(ctx, d.name, "", torso_center(y),
                                                Eigen::Vector3d::UnitY(), true, parts));
    d.girths.push_back(std::move(g));
    return absl::OkStatus();
  };

  {
    MeasurementDefinition& d =
        add("neckcircumference", "neck girth", MeasurementKind::kGirth, "neckcircumference",
            "ANSUR: just below the larynx; here midway between the jugular notch and the chin");
    const Eigen::Vector3d along = neck_back - neck_front;
    Eigen::Vector3d n = Eigen::Vector3d::UnitX().cross(along).normalized();
    if (n.y() < 0.0) n = -n;
    ASSIGN_OR_RETURN(GirthInstance g, MakeGirth(ctx, d.name, "", 0.5 * (neck_front + neck_back), n,
                                                false, {BodyPart::kHead, BodyPart::kTorso}));
    d.girths.push_back(std::move(g));
  }
  RETURN_IF_ERROR(
      horizontal_girth(add("chestcircumference", "chest / bust girth (at the bust point)",
                           MeasurementKind::kGirth, "chestcircumference", ""),
                       bust_y, torso));
  RETURN_IF_ERROR(
      horizontal_girth(add("underbustcircumference", "underbust girth (at the inframammary fold)",
                           MeasurementKind::kGirth, "", "not in ANSUR II"),
                       underbust_y, torso));
  RETURN_IF_ERROR(horizontal_girth(add("waistcircumference", "waist girth (at the navel)",
                                       MeasurementKind::kGirth, "waistcircumference", ""),
                                   navel_y, torso));
  RETURN_IF_ERROR(horizontal_girth(add("buttockcircumference", "hip girth (at the buttock point)",
                                       MeasurementKind::kGirth, "buttockcircumference", ""),
                                   buttock_y, hips));

  // Limb girths, one instance per side; `first_limb` is the thigh's definition.
  const int first_limb = static_cast<int>(set.definitions.size());
  add("thighcircumference", "thigh girth (just below the crotch)", MeasurementKind::kGirth,
      "thighcircumference", "ANSUR: at the gluteal furrow");
  add("lowerthighcircumference", "knee girth (just above the kneecap)", MeasurementKind::kGirth,
      "lowerthighcircumference", "the knee girth, taken just above the patella as ANSUR II");
  add("calfcircumference", "calf girth (largest)", MeasurementKind::kGirth, "calfcircumference",
      "");
  add("anklecircumference", "ankle girth (smallest, above the ankle joint)",
      MeasurementKind::kGirth, "anklecircumference", "");
  add("bicepscircumferenceflexed", "upper-arm girth (mid upper arm, relaxed)",
      MeasurementKind::kGirth, "bicepscircumferenceflexed",
      "ANSUR flexes the biceps; the template's arm is relaxed");
  add("forearmcircumferenceflexed", "forearm girth (20% below the elbow, relaxed)",
      MeasurementKind::kGirth, "forearmcircumferenceflexed",
      "ANSUR clenches the fist; the template's arm is relaxed");
  add("wristcircumference", "wrist girth (at the wrist joint)", MeasurementKind::kGirth,
      "wristcircumference", "");
  for (const SideLandmarks& s : sides) {
    auto push = [&](int offset, absl::StatusOr<GirthInstance> g) -> absl::Status {
      if (!g.ok()) return g.status();
      set.definitions[first_limb + offset].girths.push_back(*std::move(g));
      return absl::OkStatus();
    };
    // Thigh: across the thigh axis where it is 25 mm below the crotch's height.
    const double thigh_y = crotch_y - 0.015 * ctx.height;
    const double thigh_s = (thigh_y - s.hip.y()) / (s.knee.y() - s.hip.y());
    RETURN_IF_ERROR(push(0, LimbGirth(ctx, "thigh", s.side, s.hip, s.knee, thigh_s, s.leg)));
    RETURN_IF_ERROR(push(1, LimbGirth(ctx, "knee", s.side, s.hip, s.knee, 0.95, s.leg)));
    const double calf_s = ExtremeLimbGirth(ctx, s.knee, s.ankle, 0.1, 0.6, +1.0, s.leg);
    RETURN_IF_ERROR(push(2, LimbGirth(ctx, "calf", s.side, s.knee, s.ankle, calf_s, s.leg)));
    const double ankle_s = ExtremeLimbGirth(ctx, s.knee, s.ankle, 0.6, 0.95, -1.0, s.leg);
    RETURN_IF_ERROR(push(3, LimbGirth(ctx, "ankle", s.side, s.knee, s.ankle, ankle_s, s.leg)));
    RETURN_IF_ERROR(push(4, LimbGirth(ctx, "upper arm", s.side, s.shoulder, s.elbow, 0.5, s.arm)));
    RETURN_IF_ERROR(push(5, LimbGirth(ctx, "forearm", s.side, s.elbow, s.wrist, 0.2, s.arm)));
    RETURN_IF_ERROR(push(6, LimbGirth(ctx, "wrist", s.side, s.elbow, s.wrist, 1.0, s.arm)));
  }

  // Heights and lengths.
  {
    MeasurementDefinition& d = add("stature", "stature (top of the head above the floor)",
                                   MeasurementKind::kHeight, "stature", "");
    d.lengths.push_back({"", VertexPoint(), VertexPoint()});  // empty `from`: the top
  }
  add("crotchheight", "crotch height", MeasurementKind::kHeight, "crotchheight", "")
      .lengths.push_back({"", AtVertex(crotch), VertexPoint()});
  // The torso girths' landmark heights (the body's own navel, bust point and buttock point).
  // When one is asked, the adapter takes its girth at that height (MeasureGirthAtHeight), where
  // ANSUR II takes it, and reports here where the body's own landmark is.
  add("waistheightomphalion", "waist height (the navel: ANSUR's omphalion)",
      MeasurementKind::kHeight, "waistheightomphalion", "")
      .lengths.push_back({"", AtVertex(set.Landmark("navel")), VertexPoint()});
  add("chestheight", "chest height (the bust point)", MeasurementKind::kHeight, "chestheight",
      "ANSUR: the nipple (men) or the bust point (women); here the left bust point")
      .lengths.push_back({"", AtVertex(bust), VertexPoint()});
  add("buttockheight", "buttock height (its most posterior point)", MeasurementKind::kHeight,
      "buttockheight", "")
      .lengths.push_back({"", AtVertex(buttock), VertexPoint()});
  for (auto [girth, height] : {std::pair{"waistcircumference", "waistheightomphalion"},
                               std::pair{"chestcircumference", "chestheight"},
                               std::pair{"buttockcircumference", "buttockheight"}}) {
    set.definitions[set.Find(girth)].height_measurement = height;
  }
  add("cervicaleheight", "cervicale (C7) height", MeasurementKind::kHeight, "cervicaleheight", "")
      .lengths.push_back({"", AtVertex(cervicale), VertexPoint()});
  MeasurementDefinition& tibial =
      add("tibialheight", "tibiale (knee) height", MeasurementKind::kHeight, "tibialheight", "");
  for (const SideLandmarks& s : sides)
    tibial.lengths.push_back({s.side, AtVertex(s.tibiale), VertexPoint()});
  MeasurementDefinition& malleolus =
      add("lateralmalleolusheight", "lateral malleolus (ankle) height", MeasurementKind::kHeight,
          "lateralmalleolusheight", "");
  for (const SideLandmarks& s : sides)
    malleolus.lengths.push_back({s.side, AtVertex(s.malleolus), VertexPoint()});
  add("biacromialbreadth", "shoulder breadth (acromion to acromion)", MeasurementKind::kLength,
      "biacromialbreadth", "")
      .lengths.push_back({"", AtVertex(sides[0].acromion), AtVertex(sides[1].acromion)});
  MeasurementDefinition& upper_arm = add(
      "shoulderelbowlength", "upper-arm length (acromion to olecranon)", MeasurementKind::kLength,
      "shoulderelbowlength", "ANSUR bends the elbow 90 degrees; here the template's A-pose");
  for (const SideLandmarks& s : sides) {
    upper_arm.lengths.push_back({s.side, AtVertex(s.acromion), AtVertex(s.olecranon)});
  }
  MeasurementDefinition& forearm =
      add("radialestylionlength", "forearm length (radiale to stylion)", MeasurementKind::kLength,
          "radialestylionlength", "");
  for (const SideLandmarks& s : sides) {
    forearm.lengths.push_back({s.side, AtVertex(s.radiale), AtVertex(s.stylion)});
  }
  {
    MeasurementDefinition& d = add("thighlength", "thigh length (crotch to tibiale height)",
                                   MeasurementKind::kDerived, "", "crotchheight - tibialheight");
    d.minuend = "crotchheight";
    d.subtrahend = "tibialheight";
  }
  {
    MeasurementDefinition& d =
        add("calflength", "calf length (tibiale to lateral malleolus height)",
            MeasurementKind::kDerived, "", "tibialheight - lateralmalleolusheight");
    d.minuend = "tibialheight";
    d.subtrahend = "lateralmalleolusheight";
  }

  ASSIGN_OR_RETURN(const MeasurementInstances values, MeasureInstances(ctx.positions, set));
  for (size_t i = 0; i < set.definitions.size(); ++i) {
    const std::vector<double>& v = values[i];
    set.definitions[i].template_value = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  }
  return set;
}

double ConvexHullPerimeter(std::vector<Eigen::Vector2d> points,
                           std::vector<Eigen::Vector2d>* hull) {
  if (hull != nullptr) hull->clear();
  std::sort(points.begin(), points.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  points.erase(std::unique(points.begin(), points.end()), points.end());
  const int n = static_cast<int>(points.size());
  if (n < 2) return 0.0;
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  // Andrew's monotone chain.
  std::vector<Eigen::Vector2d> h(2 * n);
  int k = 0;
  for (int i = 0; i < n; ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], points[i]) <= 0.0) --k;
    h[k++] = points[i];
  }
  for (int i = n - 2, lower = k + 1; i >= 0; --i) {
    while (k >= lower && cross(h[k - 2], h[k - 1], points[i]) <= 0.0) --k;
    h[k++] = points[i];
  }
  h.resize(k - 1);  // the last point repeats the first
  double perimeter = 0.0;
  for (size_t i = 0; i < h.size(); ++i) perimeter += (h[(i + 1) % h.size()] - h[i]).norm();
  if (hull != nullptr) *hull = std::move(h);
  return perimeter;
}

}  // namespace tryon::body

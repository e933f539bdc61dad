#include "tests/independent_measures.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <set>
#include <utility>

#include <Eigen/Eigenvalues>

namespace tryon::testing {
namespace {

// The closest point of triangle abc to p, by the Voronoi regions of its vertices, edges and face
// (Ericson, Real-Time Collision Detection, 5.1.5), written out here on purpose.
Eigen::Vector3d ClosestOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                  const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  }
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

int Clamp(int i, int n) { return std::max(0, std::min(n - 1, i)); }

double Cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Andrew's monotone chain; the perimeter of the hull.
double HullPerimeter(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  if (p.size() < 2) return 0;
  std::vector<Eigen::Vector2d> hull(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && Cross2(hull[k - 1] - hull[k - 2], p[i] - hull[k - 2]) <= 0) --k;
    hull[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && Cross2(hull[k - 1] - hull[k - 2], p[i - 1] - hull[k - 2]) <= 0) --k;
    hull[k++] = p[i - 1];
  }
  double perimeter = 0;
  for (size_t i = 0; i + 1 < k; ++i) perimeter += (hull[i + 1] - hull[i]).norm();
  return perimeter;
}

// Every loop of the plane section; the 2-D frame is (e1, e2) about `origin`.
std::vector<TapeLoop> Section(const mesh::Positions& x, const mesh::Triangles& faces,
                              const Eigen::Vector3d& origin, const Eigen::Vector3d& normal,
                              const Eigen::Vector3d& e1, const Eigen::Vector3d& e2) {
  const int n = static_cast<int>(x.rows());
  Eigen::VectorXd side(n);
  for (int v = 0; v < n; ++v) side[v] = (x.row(v).transpose() - origin).dot(normal);
  // A vertex exactly on the plane counts as above it, so every crossing is an edge crossing.
  auto above = [&](int v) { return side[v] >= 0; };
  std::map<std::pair<int, int>, int> edge_point;
  std::vector<Eigen::Vector2d> points;
  std::vector<std::pair<int, int>> segments;
  auto point_on = [&](int a, int b) {
    const std::pair<int, int> key(std::min(a, b), std::max(a, b));
    auto [it, fresh] = edge_point.emplace(key, static_cast<int>(points.size()));
    if (fresh) {
      const double t = side[key.first] / (side[key.first] - side[key.second]);
      const Eigen::Vector3d q = x.row(key.first).transpose() +
                                t * (x.row(key.second).transpose() - x.row(key.first).transpose()) -
                                origin;
      points.emplace_back(q.dot(e1), q.dot(e2));
    }
    return it->second;
  };
  for (int f = 0; f < faces.rows(); ++f) {
    int crossing[2], found = 0;
    for (int k = 0; k < 3; ++k) {
      const int a = faces(f, k), b = faces(f, (k + 1) % 3);
      if (above(a) != above(b) && found < 2) crossing[found++] = point_on(a, b);
    }
    if (found == 2) segments.emplace_back(crossing[0], crossing[1]);
  }
  // Loops: connected components of the segments (union-find over the edge points).
  std::vector<int> parent(points.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (const auto& [a, b] : segments) parent[find(a)] = find(b);
  std::map<int, TapeLoop> by_root;
  std::vector<int> local(points.size(), -1);
  for (size_t i = 0; i < points.size(); ++i) {
    TapeLoop& loop = by_root[find(static_cast<int>(i))];
    local[i] = static_cast<int>(loop.points.size());
    loop.points.push_back(points[i]);
  }
  for (const auto& [a, b] : segments) by_root[find(a)].segments.emplace_back(local[a], local[b]);
  std::vector<TapeLoop> out;
  for (auto& [root, loop] : by_root) {
    loop.perimeter = HullPerimeter(loop.points);
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    for (const Eigen::Vector2d& p : loop.points) sum += p;
    loop.centroid = sum / static_cast<double>(loop.points.size());
    out.push_back(std::move(loop));
  }
  std::sort(out.begin(), out.end(),
            [](const TapeLoop& a, const TapeLoop& b) { return a.perimeter > b.perimeter; });
  return out;
}

// Crossing-number test against the loop's own segments (no ordering of the points needed).
bool Encloses(const TapeLoop& loop, const Eigen::Vector2d& q) {
  bool inside = false;
  for (const auto& [i, j] : loop.segments) {
    const Eigen::Vector2d& a = loop.points[i];
    const Eigen::Vector2d& b = loop.points[j];
    if ((a.y() > q.y()) != (b.y() > q.y())) {
      const double x = a.x() + (q.y() - a.y()) / (b.y() - a.y()) * (b.x() - a.x());
      if (x > q.x()) inside = !inside;
    }
  }
  return inside;
}

}  // namespace

double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const double at = q * static_cast<double>(values.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(at));
  const size_t j = std::min(values.size() - 1, i + 1);
  return values[i] + (at - static_cast<double>(i)) * (values[j] - values[i]);
}

double Mean(const std::vector<double>& values) {
  if (values.empty()) return 0;
  return std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(values.size());
}

SurfaceProbe::SurfaceProbe(const mesh::Positions& positions, const mesh::Triangles& faces)
    : positions_(positions), faces_(faces) {
  lo_ = positions_.colwise().minCoeff().transpose();
  const Eigen::Vector3d hi = positions_.colwise().maxCoeff().transpose();
  double edge_sum = 0;
  for (int f = 0; f < faces_.rows(); ++f) {
    edge_sum += (positions_.row(faces_(f, 0)) - positions_.row(faces_(f, 1))).norm();
  }
  cell_ = std::max(1e-9, 2.0 * edge_sum / std::max<Eigen::Index>(1, faces_.rows()));
  const Eigen::Vector3d extent = hi - lo_;
  // At most ~2M cells, whatever the mesh.
  while ((extent / cell_).array().ceil().prod() > 2e6) cell_ *= 1.5;
  for (int k = 0; k < 3; ++k)
    dims_[k] = std::max(1, static_cast<int>(std::ceil(extent[k] / cell_)));
  cells_.assign(static_cast<size_t>(dims_[0]) * dims_[1] * dims_[2], {});
  for (int a = 0; a < 3; ++a) {
    const int u = (a + 1) % 3, v = (a + 2) % 3;
    columns_[a].assign(static_cast<size_t>(dims_[u]) * dims_[v], {});
  }
  for (int f = 0; f < faces_.rows(); ++f) {
    Eigen::Vector3d bmin = positions_.row(faces_(f, 0)).transpose(), bmax = bmin;
    for (int k = 1; k < 3; ++k) {
      bmin = bmin.cwiseMin(positions_.row(faces_(f, k)).transpose());
      bmax = bmax.cwiseMax(positions_.row(faces_(f, k)).transpose());
    }
    int i0[3], i1[3];
    for (int k = 0; k < 3; ++k) {
      i0[k] = Clamp(static_cast<int>(std::floor((bmin[k] - lo_[k]) / cell_)), dims_[k]);
      i1[k] = Clamp(static_cast<int>(std::floor((bmax[k] - lo_[k]) / cell_)), dims_[k]);
    }
    for (int z = i0[2]; z <= i1[2]; ++z)
      for (int y = i0[1]; y <= i1[1]; ++y)
        for (int x = i0[0]; x <= i1[0]; ++x) cells_[CellIndex(x, y, z)].push_back(f);
    for (int a = 0; a < 3; ++a) {
      const int u = (a + 1) % 3, v = (a + 2) % 3;
      for (int j = i0[v]; j <= i1[v]; ++j)
        for (int i = i0[u]; i <= i1[u]; ++i) columns_[a][j * dims_[u] + i].push_back(f);
    }
  }
}

double SurfaceProbe::Distance(const Eigen::Vector3d& p) const {
  return NearestFacing(p, Eigen::Vector3d::Zero(), -2.0, std::numeric_limits<double>::infinity())
      .distance;
}

SurfaceProbe::Nearest SurfaceProbe::NearestFacing(const Eigen::Vector3d& p,
                                                  const Eigen::Vector3d& facing, double min_cosine,
                                                  double max_distance) const {
  int c[3];
  for (int k = 0; k < 3; ++k) c[k] = static_cast<int>(std::floor((p[k] - lo_[k]) / cell_));
  // Shells of cells (Chebyshev index distance r) from p's cell outwards, starting where the
  // grid begins; after shell r, nothing unvisited is nearer than r cells.
  int r0 = 0, r_max = 0;
  for (int k = 0; k < 3; ++k) {
    r0 = std::max({r0, -c[k], c[k] - (dims_[k] - 1)});
    r_max = std::max({r_max, std::abs(c[k]), std::abs(c[k] - (dims_[k] - 1))});
  }
  Nearest best;
  best.distance = std::numeric_limits<double>::infinity();
  std::vector<char> seen(faces_.rows(), 0);
  const bool any_facing = facing.isZero();
  for (int r = r0; r <= r_max; ++r) {
    if ((r - 1) * cell_ > max_distance) break;  // nothing unvisited is within reach
    const int x0 = std::max(0, c[0] - r), x1 = std::min(dims_[0] - 1, c[0] + r);
    const int y0 = std::max(0, c[1] - r), y1 = std::min(dims_[1] - 1, c[1] + r);
    const int z0 = std::max(0, c[2] - r), z1 = std::min(dims_[2] - 1, c[2] + r);
    auto visit = [&](int x, int y, int z) {
      for (int f : cells_[CellIndex(x, y, z)]) {
        if (seen[f]) continue;
        seen[f] = 1;
        const Eigen::Vector3d a = positions_.row(faces_(f, 0)).transpose(),
                              b = positions_.row(faces_(f, 1)).transpose(),
                              cc = positions_.row(faces_(f, 2)).transpose();
        if (!any_facing) {
          const Eigen::Vector3d n = (b - a).cross(cc - a);
          if (!(n.dot(facing) >= min_cosine * n.norm())) continue;
        }
        const Eigen::Vector3d q = ClosestOnTriangle(p, a, b, cc);
        const double d = (q - p).norm();
        if (d < best.distance && d <= max_distance) best = {f, q, d};
      }
    };
    for (int x = x0; x <= x1; ++x) {
      for (int y = y0; y <= y1; ++y) {
        if (std::abs(x - c[0]) == r || std::abs(y - c[1]) == r) {
          for (int z = z0; z <= z1; ++z) visit(x, y, z);  // the shell's side walls
        } else {
          if (c[2] - r >= 0) visit(x, y, c[2] - r);  // its floor and its lid
          if (r > 0 && c[2] + r < dims_[2]) visit(x, y, c[2] + r);
        }
      }
    }
    if (best.distance <= r * cell_) break;
  }
  return best;
}

int SurfaceProbe::Crossings(const Eigen::Vector3d& p, int axis) const {
  const int u = (axis + 1) % 3, v = (axis + 2) % 3;
  const int iu = static_cast<int>(std::floor((p[u] - lo_[u]) / cell_));
  const int iv = static_cast<int>(std::floor((p[v] - lo_[v]) / cell_));
  if (iu < 0 || iv < 0 || iu >= dims_[u] || iv >= dims_[v]) return 0;
  int crossings = 0;
  // The ray is nudged off the axis-aligned grid lines by a tiny irrational fraction of a cell, so
  // a symmetric mesh's edges and vertices (a sphere's poles on the axes) are not hit exactly; a
  // crossing then counts once, the triangle's interior strictly.
  const Eigen::Vector2d q(p[u] + 0.7548776662e-6 * cell_, p[v] + 0.5698402910e-6 * cell_);
  for (int f : columns_[axis][iv * dims_[u] + iu]) {
    Eigen::Vector3d t[3];
    Eigen::Vector2d s[3];
    for (int k = 0; k < 3; ++k) {
      t[k] = positions_.row(faces_(f, k)).transpose();
      s[k] = Eigen::Vector2d(t[k][u], t[k][v]);
    }
    const double area = Cross2(s[1] - s[0], s[2] - s[0]);
    if (area == 0) continue;
    const double w0 = Cross2(s[1] - q, s[2] - q) / area;
    const double w1 = Cross2(s[2] - q, s[0] - q) / area;
    const double w2 = 1.0 - w0 - w1;
    if (w0 <= 0 || w1 <= 0 || w2 <= 0) continue;
    const double hit = w0 * t[0][axis] + w1 * t[1][axis] + w2 * t[2][axis];
    if (hit > p[axis]) ++crossings;
  }
  return crossings;
}

bool SurfaceProbe::Inside(const Eigen::Vector3d& p) const {
  int votes = 0;
  for (int axis = 0; axis < 3; ++axis) votes += Crossings(p, axis) % 2;
  return votes >= 2;
}

DistanceSummary MeasureAgainstSurface(const mesh::Positions& points, const SurfaceProbe& surface) {
  DistanceSummary s;
  std::vector<double> d(points.rows());
  int inside = 0;
  for (int i = 0; i < points.rows(); ++i) {
    const Eigen::Vector3d p = points.row(i).transpose();
    d[i] = surface.Distance(p);
    inside += surface.Inside(p);
  }
  s.count = static_cast<int>(points.rows());
  s.mean = Mean(d);
  s.p95 = Quantile(d, 0.95);
  s.max = d.empty() ? 0 : *std::max_element(d.begin(), d.end());
  s.inside_share = s.count ? static_cast<double>(inside) / s.count : 0;
  return s;
}

std::vector<double> SignedDistances(const mesh::Positions& points, const SurfaceProbe& surface) {
  std::vector<double> d(points.rows());
  for (int i = 0; i < points.rows(); ++i) {
    const Eigen::Vector3d p = points.row(i).transpose();
    d[i] = surface.Inside(p) ? -surface.Distance(p) : surface.Distance(p);
  }
  return d;
}

ClearanceChange MeasureClearanceChange(const mesh::Positions& before,
                                       const SurfaceProbe& before_body,
                                       const mesh::Positions& after,
                                       const SurfaceProbe& after_body) {
  const std::vector<double> a = SignedDistances(before, before_body);
  const std::vector<double> b = SignedDistances(after, after_body);
  std::vector<double> change(std::min(a.size(), b.size()));
  for (size_t i = 0; i < change.size(); ++i) change[i] = std::abs(b[i] - a[i]);
  return {Mean(change), Quantile(change, 0.95)};
}

StretchSummary MeasureStretch(const mesh::Positions& rest, const mesh::Positions& deformed,
                              const mesh::Triangles& faces) {
  std::set<std::pair<int, int>> edges;
  for (int f = 0; f < faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = faces(f, k), b = faces(f, (k + 1) % 3);
      edges.emplace(std::min(a, b), std::max(a, b));
    }
  }
  StretchSummary s;
  s.min = std::numeric_limits<double>::infinity();
  s.max = 0;
  int within = 0;
  for (const auto& [a, b] : edges) {
    const double r0 = (rest.row(a) - rest.row(b)).norm();
    if (r0 <= 0) continue;
    const double ratio = (deformed.row(a) - deformed.row(b)).norm() / r0;
    within += ratio >= 0.9 && ratio <= 1.1;
    s.min = std::min(s.min, ratio);
    s.max = std::max(s.max, ratio);
    ++s.edges;
  }
  s.within_10pct_share = s.edges ? static_cast<double>(within) / s.edges : 0;
  if (s.edges == 0) s.min = 0;
  return s;
}

FoldSummary MeasureFolds(const mesh::Positions& positions, const mesh::Triangles& faces,
                         double min_area) {
  FoldSummary s;
  std::vector<Eigen::Vector3d> normal(faces.rows());
  for (int f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3d a = positions.row(faces(f, 0)), b = positions.row(faces(f, 1)),
                          c = positions.row(faces(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);
    if (0.5 * n.norm() < min_area) ++s.degenerate;
    normal[f] = n.normalized();
  }
  std::map<std::pair<int, int>, std::vector<int>> by_edge;
  for (int f = 0; f < faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = faces(f, k), b = faces(f, (k + 1) % 3);
      by_edge[{std::min(a, b), std::max(a, b)}].push_back(f);
    }
  }
  std::vector<char> folded(faces.rows(), 0);
  const double cos_limit = std::cos(120.0 * M_PI / 180.0);
  for (const auto& [edge, fs] : by_edge) {
    if (fs.size() != 2) continue;
    if (normal[fs[0]].dot(normal[fs[1]]) < cos_limit) folded[fs[0]] = folded[fs[1]] = 1;
  }
  s.folded_faces = static_cast<int>(std::count(folded.begin(), folded.end(), 1));
  return s;
}

std::vector<TapeLoop> HorizontalSection(const mesh::Positions& positions,
                                        const mesh::Triangles& faces, double height) {
  return Section(positions, faces, Eigen::Vector3d(0, height, 0), Eigen::Vector3d::UnitY(),
                 Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitZ());
}

std::vector<TapeLoop> PlaneSection(const mesh::Positions& positions, const mesh::Triangles& faces,
                                   const Eigen::Vector3d& point, const Eigen::Vector3d& normal) {
  const Eigen::Vector3d n = normal.normalized();
  const Eigen::Vector3d helper =
      std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d e1 = n.cross(helper).normalized(), e2 = n.cross(e1);
  return Section(positions, faces, point, n, e1, e2);
}

double HullPerimeterOfLoops(const std::vector<const TapeLoop*>& loops) {
  std::vector<Eigen::Vector2d> points;
  for (const TapeLoop* loop : loops) {
    points.insert(points.end(), loop->points.begin(), loop->points.end());
  }
  return HullPerimeter(std::move(points));
}

double GirthAround(const std::vector<TapeLoop>& loops, const Eigen::Vector2d& around) {
  double best = 0;
  for (const TapeLoop& loop : loops) {
    if (!Encloses(loop, around)) continue;
    if (best == 0 || loop.perimeter < best) best = loop.perimeter;
  }
  return best;
}

Eigen::Vector3d LeastSquaresPlaneNormal(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points) mean += p;
  mean /= std::max<size_t>(1, points.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : points) covariance += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);
  return eigen.eigenvectors().col(0);  // eigenvalues ascending
}

double TapeAt(const mesh::Positions& positions, const mesh::Triangles& faces,
              const Eigen::Vector3d& point, const Eigen::Vector3d& normal) {
  return GirthAround(PlaneSection(positions, faces, point, normal), Eigen::Vector2d::Zero());
}

}  // namespace tryon::testing

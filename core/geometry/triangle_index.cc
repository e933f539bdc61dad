#include "core/geometry/triangle_index.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <numeric>
#include <unordered_map>
#include <utility>

namespace tryon::geometry {
namespace {

constexpr int kLeafSize = 4;

// Closest point of triangle (a, b, c) to p by Voronoi regions (Ericson, Real-Time Collision
// Detection, 5.1.5), returning the barycentric weights of the point.
Eigen::Vector3d ClosestBarycentric(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                   const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0)) return {1, 0, 0};  // degenerate triangle: its first corner
  const double v = vb / denom, w = vc / denom;
  return {1 - v - w, v, w};
}

double BoxSquaredDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& lo,
                          const Eigen::Vector3d& hi) {
  const Eigen::Vector3d d = (lo - p).cwiseMax(p - hi).cwiseMax(0.0);
  return d.squaredNorm();
}

}  // namespace

TriangleIndex::TriangleIndex(const mesh::Positions& positions, const mesh::Triangles& faces,
                             const std::vector<int>& face_groups)
    : positions_(positions) {
  const int nv = static_cast<int>(positions.rows());
  std::vector<int> kept;
  kept.reserve(faces.rows());
  for (int f = 0; f < faces.rows(); ++f) {
    bool ok = true;
    for (int k = 0; k < 3; ++k) ok = ok && faces(f, k) >= 0 && faces(f, k) < nv;
    if (ok) kept.push_back(f);
  }
  faces_.resize(static_cast<int>(kept.size()), 3);
  for (size_t i = 0; i < kept.size(); ++i) faces_.row(i) = faces.row(kept[i]);
  face_groups_.assign(kept.size(), -1);
  if (static_cast<Eigen::Index>(face_groups.size()) == faces.rows()) {
    for (size_t i = 0; i < kept.size(); ++i) face_groups_[i] = std::max(-1, face_groups[kept[i]]);
  }

  const int nf = num_faces();
  face_normals_.assign(nf, Eigen::Vector3d::Zero());
  for (int f = 0; f < nf; ++f) {
    const Eigen::Vector3d a = positions_.row(faces_(f, 0)).transpose();
    const Eigen::Vector3d n =
        (Eigen::Vector3d(positions_.row(faces_(f, 1)).transpose()) - a)
            .cross(Eigen::Vector3d(positions_.row(faces_(f, 2)).transpose()) - a);
    const double len = n.norm();
    if (len > 0) face_normals_[f] = n / len;
  }
  pseudo_normals_ = std::make_shared<PseudoNormals>();

  if (nf == 0) return;
  std::vector<Eigen::Vector3d> centroids(nf);
  for (int f = 0; f < nf; ++f)
    centroids[f] =
        (positions_.row(faces_(f, 0)) + positions_.row(faces_(f, 1)) + positions_.row(faces_(f, 2)))
            .transpose() /
        3.0;
  order_.resize(nf);
  std::iota(order_.begin(), order_.end(), 0);
  nodes_.reserve(2 * nf / kLeafSize + 2);
  node_content_.reserve(2 * nf / kLeafSize + 2);
  Build(0, nf, centroids);
  slot_corners_.resize(nf);
  slot_normals_.resize(nf);
  slot_groups_.resize(nf);
  for (int i = 0; i < nf; ++i) {
    const int f = order_[i];
    slot_corners_[i] = {positions_.row(faces_(f, 0)).transpose(),
                        positions_.row(faces_(f, 1)).transpose(),
                        positions_.row(faces_(f, 2)).transpose()};
    slot_normals_[i] = face_normals_[f];
    slot_groups_[i] = face_groups_[f];
  }
}

const TriangleIndex::PseudoNormals& TriangleIndex::pseudo_normals() const {
  std::call_once(pseudo_normals_->once, [&] {
    PseudoNormals& out = *pseudo_normals_;
    const int nf = num_faces();
    out.vertex.assign(positions_.rows(), Eigen::Vector3d::Zero());
    out.edge.assign(3 * nf, Eigen::Vector3d::Zero());
    std::unordered_map<uint64_t, Eigen::Vector3d> edge_sum;
    edge_sum.reserve(3 * nf);
    auto edge_key = [](int a, int b) {
      return (static_cast<uint64_t>(std::min(a, b)) << 32) | static_cast<uint32_t>(std::max(a, b));
    };
    for (int f = 0; f < nf; ++f) {
      Eigen::Vector3d corner[3];
      for (int k = 0; k < 3; ++k) corner[k] = positions_.row(faces_(f, k)).transpose();
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d e1 = corner[(k + 1) % 3] - corner[k];
        const Eigen::Vector3d e2 = corner[(k + 2) % 3] - corner[k];
        const double denom = e1.norm() * e2.norm();
        const double angle = denom > 0 ? std::acos(std::clamp(e1.dot(e2) / denom, -1.0, 1.0)) : 0;
        out.vertex[faces_(f, k)] += angle * face_normals_[f];
        // try_emplace: Eigen's default constructor leaves a vector uninitialised.
        auto [it, inserted] = edge_sum.try_emplace(edge_key(faces_(f, k), faces_(f, (k + 1) % 3)),
                                                   Eigen::Vector3d::Zero());
        it->second += face_normals_[f];
      }
    }
    for (int f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k)
        out.edge[3 * f + k] = edge_sum.at(edge_key(faces_(f, k), faces_(f, (k + 1) % 3)));
  });
  return *pseudo_normals_;
}

int TriangleIndex::Build(int begin, int end, std::vector<Eigen::Vector3d>& centroids) {
  const int id = static_cast<int>(nodes_.size());
  nodes_.push_back(Node{});
  node_content_.push_back(NodeContent{});
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  Eigen::Vector3d clo = lo, chi = hi, nlo = lo, nhi = hi;
  uint64_t groups = 0;
  for (int i = begin; i < end; ++i) {
    const int f = order_[i];
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d p = positions_.row(faces_(f, k)).transpose();
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    clo = clo.cwiseMin(centroids[f]);
    chi = chi.cwiseMax(centroids[f]);
    nlo = nlo.cwiseMin(face_normals_[f]);
    nhi = nhi.cwiseMax(face_normals_[f]);
    groups |= GroupBit(face_groups_[f]);
  }
  nodes_[id].lo = lo;
  nodes_[id].hi = hi;
  node_content_[id] = {nlo, nhi, groups};
  nodes_[id].begin = begin;
  nodes_[id].end = end;
  int axis = 0;
  (chi - clo).maxCoeff(&axis);
  if (end - begin <= kLeafSize || chi[axis] == clo[axis]) return id;
  const int mid = begin + (end - begin) / 2;
  std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                   [&](int a, int b) { return centroids[a][axis] < centroids[b][axis]; });
  const int left = Build(begin, mid, centroids);
  const int right = Build(mid, end, centroids);
  nodes_[id].left = left;
  nodes_[id].right = right;
  return id;
}

TriangleIndex::Hit TriangleIndex::FaceHit(const Eigen::Vector3d& query, int f) const {
  const Eigen::Vector3d a = positions_.row(faces_(f, 0)).transpose();
  const Eigen::Vector3d b = positions_.row(faces_(f, 1)).transpose();
  const Eigen::Vector3d c = positions_.row(faces_(f, 2)).transpose();
  const Eigen::Vector3d w = ClosestBarycentric(query, a, b, c);
  const Eigen::Vector3d p = w[0] * a + w[1] * b + w[2] * c;
  return Hit{f, p, w, (p - query).squaredNorm()};
}

template <typename AdmitNode, typename AdmitFace>
TriangleIndex::Hit TriangleIndex::Search(const Eigen::Vector3d& query, int hint,
                                         const AdmitNode& admit_node, const AdmitFace& admit_face,
                                         bool check_before_distance, double bound) const {
  constexpr double kInfinity = std::numeric_limits<double>::infinity();
  Hit best;
  // Strictly below the bound from here on: nudged up by one ulp so that faces at exactly the
  // bound (or the hint's distance, so ties keep the hint) are still visited.
  best.squared_distance = std::nextafter(bound, kInfinity);
  if (nodes_.empty()) return best;
  if (hint >= 0 && hint < num_faces() && admit_face(-1 - hint)) {
    const Hit at_hint = FaceHit(query, hint);
    if (at_hint.squared_distance <= bound) {
      best = at_hint;
      best.squared_distance = std::nextafter(best.squared_distance, kInfinity);
    }
  }
  int best_slot = -1;  // the face's slot in order_ once one beats the hint
  // Depth-first with the nearer box first; boxes farther than the best hit are skipped.
  std::pair<int, double> stack[128];
  int top = 0;
  if (admit_node(0)) stack[top++] = {0, BoxSquaredDistance(query, nodes_[0].lo, nodes_[0].hi)};
  while (top > 0) {
    const auto [id, box_d2] = stack[--top];
    if (box_d2 >= best.squared_distance) continue;
    const Node& node = nodes_[id];
    if (node.left < 0) {
      for (int i = node.begin; i < node.end; ++i) {
        if (check_before_distance && !admit_face(i)) continue;
        const Corners& t = slot_corners_[i];
        // The distance to the face's plane bounds the distance to the face from below.
        const double plane = slot_normals_[i].dot(query - t.a);
        if (plane * plane >= best.squared_distance) continue;
        const Eigen::Vector3d w = ClosestBarycentric(query, t.a, t.b, t.c);
        const Eigen::Vector3d p = w[0] * t.a + w[1] * t.b + w[2] * t.c;
        const double d2 = (p - query).squaredNorm();
        if (d2 < best.squared_distance && (check_before_distance || admit_face(i))) {
          best.squared_distance = d2;
          best.point = p;
          best.barycentric = w;
          best_slot = i;
        }
      }
      continue;
    }
    const bool left_ok = admit_node(node.left), right_ok = admit_node(node.right);
    const double dl = left_ok
                          ? BoxSquaredDistance(query, nodes_[node.left].lo, nodes_[node.left].hi)
                          : std::numeric_limits<double>::infinity();
    const double dr = right_ok
                          ? BoxSquaredDistance(query, nodes_[node.right].lo, nodes_[node.right].hi)
                          : std::numeric_limits<double>::infinity();
    // The farther child goes on the stack first, so the nearer one is searched first.
    const bool left_first = dl < dr;
    if (left_first ? right_ok : left_ok) {
      stack[top++] = left_first ? std::pair{node.right, dr} : std::pair{node.left, dl};
    }
    if (left_first ? left_ok : right_ok) {
      stack[top++] = left_first ? std::pair{node.left, dl} : std::pair{node.right, dr};
    }
  }
  if (best_slot >= 0) best.face = order_[best_slot];
  best.squared_distance = best.face >= 0 ? (best.point - query).squaredNorm() : kInfinity;
  return best;
}

TriangleIndex::Hit TriangleIndex::Closest(const Eigen::Vector3d& query) const {
  return Search(
      query, -1, [](int) { return true; }, [](int) { return true; }, true);
}

TriangleIndex::Hit TriangleIndex::ClosestIf(const Eigen::Vector3d& query,
                                            const std::function<bool(int)>& accept,
                                            int hint) const {
  if (!accept)
    return Search(
        query, hint, [](int) { return true; }, [](int) { return true; }, true);
  // admit_face takes a slot of order_, or -1 - face for the hint.
  return Search(
      query, hint, [](int) { return true; },
      [&](int slot) { return accept(slot < 0 ? -1 - slot : order_[slot]); }, false);
}

TriangleIndex::Hit TriangleIndex::ClosestIf(const Eigen::Vector3d& query, const FaceFilter& filter,
                                            int hint) const {
  const bool facing = !filter.facing.isZero(0.0);
  const bool in_set = filter.group_set != 0;
  const bool grouped = in_set || filter.group >= 0;
  // The node bits (GroupBit) of every admissible group; shared bits only cost visits.
  uint64_t group_bits = GroupBit(-1);
  if (in_set) {
    for (int g = 0; g < 64; ++g)
      if ((filter.group_set >> g) & 1) group_bits |= GroupBit(g);
  } else {
    group_bits |= GroupBit(filter.group);
  }
  const Eigen::Vector3d& d = filter.facing;
  auto admit_node = [&](int id) {
    const NodeContent& c = node_content_[id];
    if (grouped && (c.groups & group_bits) == 0) return false;
    if (!facing) return true;
    // The largest n . d over the box of the subtree's normals.
    const double bound = std::max(d.x() * c.normal_lo.x(), d.x() * c.normal_hi.x()) +
                         std::max(d.y() * c.normal_lo.y(), d.y() * c.normal_hi.y()) +
                         std::max(d.z() * c.normal_lo.z(), d.z() * c.normal_hi.z());
    return bound > filter.min_cosine;
  };
  auto admit_face = [&](int slot) {
    const int group = slot < 0 ? face_groups_[-1 - slot] : slot_groups_[slot];
    if (grouped && group >= 0 &&
        (in_set ? group >= 64 || ((filter.group_set >> group) & 1) == 0 : group != filter.group)) {
      return false;
    }
    const Eigen::Vector3d& n = slot < 0 ? face_normals_[-1 - slot] : slot_normals_[slot];
    return !facing || n.dot(d) > filter.min_cosine;
  };
  return Search(query, hint, admit_node, admit_face, true,
                filter.max_distance * filter.max_distance);
}

double TriangleIndex::SignedDistance(const Eigen::Vector3d& query, Hit* hit) const {
  const Hit h = Closest(query);
  if (hit) *hit = h;
  if (h.face < 0) return std::numeric_limits<double>::infinity();
  // The closest feature: a corner when one weight is (nearly) 1, an edge when one is (nearly) 0.
  constexpr double kEps = 1e-9;
  Eigen::Vector3d normal = face_normals_[h.face];
  int zeros = 0, zero_k = -1;
  for (int k = 0; k < 3; ++k)
    if (h.barycentric[k] <= kEps) {
      ++zeros;
      zero_k = k;
    }
  if (zeros >= 2) {
    int corner = 0;
    h.barycentric.maxCoeff(&corner);
    normal = pseudo_normals().vertex[faces_(h.face, corner)];
  } else if (zeros == 1) {
    // The edge opposite corner zero_k runs from corner (zero_k + 1) to (zero_k + 2).
    normal = pseudo_normals().edge[3 * h.face + (zero_k + 1) % 3];
  }
  const double distance = std::sqrt(h.squared_distance);
  return (query - h.point).dot(normal) < 0 ? -distance : distance;
}

const TriangleIndex& IndexOrBuild(const TriangleIndex* given, const mesh::Positions& positions,
                                  const mesh::Triangles& faces,
                                  std::unique_ptr<TriangleIndex>& owned) {
  if (given != nullptr) return *given;
  owned = std::make_unique<TriangleIndex>(positions, faces);
  return *owned;
}

}  // namespace tryon::geometry

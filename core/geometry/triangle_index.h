#pragma once
// TriangleIndex: a bounding-volume hierarchy over a triangle mesh's faces for closest-point and
// signed-distance queries (ICP against a surface, binding a garment to a body, penetration tests,
// cloth collisions). Built once in O(F log F) from a copy of the geometry; queries are const and
// safe to run from many threads at once.
//
// The sign of SignedDistance comes from the angle-weighted pseudo-normal of the closest feature
// (face, edge or vertex; Baerentzen and Aanaes 2005): exact for closed, consistently oriented,
// manifold surfaces, and a sound local answer near open borders or small holes.

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <vector>

#include <Eigen/Core>

#include "core/mesh/tri_mesh.h"

namespace tryon::geometry {

class TriangleIndex {
 public:
  struct Hit {
    int face = -1;  // -1 when no face qualified (empty mesh, or nothing accepted)
    Eigen::Vector3d point = Eigen::Vector3d::Zero();
    // Weights of the face's three corners: point = sum_k barycentric[k] * corner_k.
    Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();
    double squared_distance = 0;
  };

  // What ClosestIf(query, FaceFilter) admits, tested inside the tree: each node records the
  // groups and the range of face normals below it, so subtrees without an admissible face are
  // skipped instead of visited face by face (a selective std::function predicate, e.g. the ICP's
  // panel and normal rules, otherwise visits every rejected face closer than the answer).
  struct FaceFilter {
    // Faces whose unit normal n has n . facing > min_cosine; facing = 0: any normal.
    Eigen::Vector3d facing = Eigen::Vector3d::Zero();
    double min_cosine = 0.0;
    // Faces of this group or of group -1 (see the constructor); -1: any group.
    int group = -1;
    // Nonzero: faces of group -1 or of a group g in [0, 64) with bit g set, in place of `group`
    // (a set of groups, e.g. every face-part mask that contains one body part).
    uint64_t group_set = 0;
    // Faces farther from the query than this (>= 0) are not admitted: the search starts with this
    // bound (a caller that rejects far answers anyway saves the whole walk to them).
    double max_distance = std::numeric_limits<double>::infinity();
  };

  // Faces with an index out of range are skipped (validate the mesh first). `face_groups`: one
  // per face (e.g. sewing-pattern panels; -1 = no group) for FaceFilter::group; empty = all -1.
  TriangleIndex(const mesh::Positions& positions, const mesh::Triangles& faces,
                const std::vector<int>& face_groups = {});

  int num_faces() const { return static_cast<int>(faces_.rows()); }

  Hit Closest(const Eigen::Vector3d& query) const;
  // The closest point on a face that `accept` admits (e.g. a normal check); face = -1 if none.
  // `hint`: a face likely to be close (the previous answer of an iteration); when accepted its
  // distance bounds the search from the start, which prunes most of the tree. The same closest
  // distance (between faces at exactly equal distance either may be returned).
  Hit ClosestIf(const Eigen::Vector3d& query, const std::function<bool(int)>& accept,
                int hint = -1) const;
  // The closest point on a face that `filter` admits; `hint` as above. The same answer as
  // ClosestIf with the equivalent predicate, at the cost of the admissible faces near the query.
  Hit ClosestIf(const Eigen::Vector3d& query, const FaceFilter& filter, int hint = -1) const;
  // Distance to the surface, negative inside. Returns +inf for an empty mesh. When `hit` is
  // given it receives the closest point.
  double SignedDistance(const Eigen::Vector3d& query, Hit* hit = nullptr) const;

  // Unit face normal (zero for a degenerate face), counter-clockwise orientation.
  const Eigen::Vector3d& face_normal(int face) const { return face_normals_[face]; }

 private:
  struct Node {
    Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
    int left = -1, right = -1;  // children, or -1 for a leaf
    int begin = 0, end = 0;     // range in order_ (and the per-slot arrays) for a leaf
  };
  // What a node's subtree holds, for FaceFilter pruning (kept apart from Node so that the
  // unfiltered search walks smaller nodes).
  struct NodeContent {
    Eigen::Vector3d normal_lo = Eigen::Vector3d::Zero(), normal_hi = Eigen::Vector3d::Zero();
    uint64_t groups = 0;  // bit 0: group -1; bit 1 + g % 63: group g
  };
  struct Corners {
    Eigen::Vector3d a, b, c;
  };
  int Build(int begin, int end, std::vector<Eigen::Vector3d>& centroids);
  // Depth-first search with the nearer box first. `admit_node(id)` may skip a subtree,
  // `admit_face(slot)` (a position in order_) a face; `check_before_distance`: admit_face is
  // cheap and runs before the face's distance is computed, else only for closer faces. `bound`:
  // squared distance beyond which nothing is admitted (+inf: no bound).
  template <typename AdmitNode, typename AdmitFace>
  Hit Search(const Eigen::Vector3d& query, int hint, const AdmitNode& admit_node,
             const AdmitFace& admit_face, bool check_before_distance,
             double bound = std::numeric_limits<double>::infinity()) const;
  Hit FaceHit(const Eigen::Vector3d& query, int face) const;
  static uint64_t GroupBit(int group) { return group < 0 ? 1u : uint64_t{1} << (1 + group % 63); }

  mesh::Positions positions_;
  mesh::Triangles faces_;
  std::vector<int> order_;
  std::vector<Node> nodes_;
  std::vector<NodeContent> node_content_;
  // Per slot of order_ (leaf order, so a leaf reads contiguous memory): the face's corners,
  // unit normal and group.
  std::vector<Corners> slot_corners_;
  std::vector<Eigen::Vector3d> slot_normals_;
  std::vector<int> slot_groups_;
  std::vector<int> face_groups_;  // per face, -1 when none were given
  std::vector<Eigen::Vector3d> face_normals_;
  // The pseudo-normals serve SignedDistance only: computed on its first call (an edge map over
  // the whole mesh, a third of the construction's time that closest-point users never need).
  // Shared by copies, which hold the same geometry.
  struct PseudoNormals {
    std::once_flag once;
    std::vector<Eigen::Vector3d> vertex;  // angle-weighted
    // edge[3 f + k]: edge from corner k to corner (k + 1) % 3 of face f, the sum of the unit
    // normals of the faces sharing it.
    std::vector<Eigen::Vector3d> edge;
  };
  const PseudoNormals& pseudo_normals() const;
  std::shared_ptr<PseudoNormals> pseudo_normals_;
};

// `given` when the caller has the mesh's index, else one built into `owned` (which must outlive
// the returned reference): for functions that take an optional prebuilt index.
const TriangleIndex& IndexOrBuild(const TriangleIndex* given, const mesh::Positions& positions,
                                  const mesh::Triangles& faces,
                                  std::unique_ptr<TriangleIndex>& owned);

}  // namespace tryon::geometry

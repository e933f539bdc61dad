#pragma once
// TriangleIndex: a bounding-volume hierarchy over a triangle mesh's faces for closest-point and
// signed-distance queries (ICP against a surface, binding a garment to a body, penetration tests,
// cloth collisions). Built once in O(F log F) from a copy of the geometry; queries are const and
// safe to run from many threads at once.
//
// The sign of SignedDistance comes from the angle-weighted pseudo-normal of the closest feature
// (face, edge or vertex; Baerentzen and Aanaes 2005): exact for closed, consistently oriented,
// manifold surfaces, and a sound local answer near open borders or small holes.

#include <functional>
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

  // Faces with an index out of range are skipped (validate the mesh first).
  TriangleIndex(const mesh::Positions& positions, const mesh::Triangles& faces);

  int num_faces() const { return static_cast<int>(faces_.rows()); }

  Hit Closest(const Eigen::Vector3d& query) const;
  // The closest point on a face that `accept` admits (e.g. a normal check); face = -1 if none.
  // `hint`: a face likely to be close (the previous answer of an iteration); when accepted its
  // distance bounds the search from the start, which prunes most of the tree. The same closest
  // distance (between faces at exactly equal distance either may be returned).
  Hit ClosestIf(const Eigen::Vector3d& query, const std::function<bool(int)>& accept,
                int hint = -1) const;
  // Distance to the surface, negative inside. Returns +inf for an empty mesh. When `hit` is
  // given it receives the closest point.
  double SignedDistance(const Eigen::Vector3d& query, Hit* hit = nullptr) const;

  // Unit face normal (zero for a degenerate face), counter-clockwise orientation.
  const Eigen::Vector3d& face_normal(int face) const { return face_normals_[face]; }

 private:
  struct Node {
    Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
    int left = -1, right = -1;  // children, or -1 for a leaf
    int begin = 0, end = 0;     // range in order_ for a leaf
  };
  int Build(int begin, int end, std::vector<Eigen::Vector3d>& centroids);
  Hit Search(const Eigen::Vector3d& query, const std::function<bool(int)>* accept,
             int hint = -1) const;
  Hit FaceHit(const Eigen::Vector3d& query, int face) const;

  mesh::Positions positions_;
  mesh::Triangles faces_;
  std::vector<int> order_;
  std::vector<Node> nodes_;
  std::vector<Eigen::Vector3d> face_normals_;
  std::vector<Eigen::Vector3d> vertex_pseudo_normals_;  // angle-weighted
  // edge_pseudo_normals_[3 f + k]: edge from corner k to corner (k + 1) % 3 of face f, the sum
  // of the unit normals of the faces sharing it.
  std::vector<Eigen::Vector3d> edge_pseudo_normals_;
};

}  // namespace tryon::geometry

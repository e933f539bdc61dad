#pragma once
// Measures that tests apply to a job's output, written apart from the code under test: nothing
// here includes core/geometry, core/fitting or core/body, uses CGAL, or reads a result's
// self-reported figures. Plain Eigen, brute force over uniform grids, the simplest algorithms
// that are obviously right (see tests/README.md, "How a real-data test is written"). A bug in a
// stage's own distance query, inside test or girth cannot then hide in the test's measure too.
//
// Units are whatever the meshes are in (millimetres in every real-data test).

#include <utility>
#include <vector>

#include <Eigen/Core>

#include "core/mesh/tri_mesh.h"

namespace tryon::testing {

// The q-quantile (0..1, linear between order statistics) of `values`; 0 for none.
double Quantile(std::vector<double> values, double q);
double Mean(const std::vector<double>& values);

// A closed triangle surface to measure points against (a body). Triangles are bucketed on a
// uniform grid (cells about twice the mean edge length); the distance query visits shells of
// cells outwards until no closer triangle can remain, the inside test casts rays along +x, +y and
// +z through per-axis 2-D buckets and takes the majority of the three crossing parities (so a ray
// grazing an edge or a small hole does not decide alone).
class SurfaceProbe {
 public:
  SurfaceProbe(const mesh::Positions& positions, const mesh::Triangles& faces);

  // Unsigned distance from p to the nearest point of the surface.
  double Distance(const Eigen::Vector3d& p) const;

  // The nearest point of the triangles whose unit normal n has n . facing >= min_cosine (any
  // triangle when facing is zero), within max_distance of p; face -1 when there is none.
  struct Nearest {
    int face = -1;
    Eigen::Vector3d point = Eigen::Vector3d::Zero();
    double distance = 0;
  };
  Nearest NearestFacing(const Eigen::Vector3d& p, const Eigen::Vector3d& facing, double min_cosine,
                        double max_distance) const;
  // Inside the closed surface, by ray-crossing parity (majority of three axis rays).
  bool Inside(const Eigen::Vector3d& p) const;

 private:
  int CellIndex(int x, int y, int z) const { return (z * dims_[1] + y) * dims_[0] + x; }
  int Crossings(const Eigen::Vector3d& p, int axis) const;

  mesh::Positions positions_;
  mesh::Triangles faces_;
  Eigen::Vector3d lo_;
  double cell_ = 1.0;
  int dims_[3] = {1, 1, 1};
  std::vector<std::vector<int>> cells_;  // 3-D buckets of triangles
  // Per ray axis a 2-D grid over the other two axes (same cell size), buckets of triangles.
  std::vector<std::vector<int>> columns_[3];
};

// Distances of a point set to a surface: mean, p95, max, and the share of points inside it.
struct DistanceSummary {
  double mean = 0, p95 = 0, max = 0;
  double inside_share = 0;
  int count = 0;
};
DistanceSummary MeasureAgainstSurface(const mesh::Positions& points, const SurfaceProbe& surface);

// Per point, its distance to the surface, negative inside it.
std::vector<double> SignedDistances(const mesh::Positions& points, const SurfaceProbe& surface);

// How a garment's clearance over a body changed, vertex by vertex: |signed distance of vertex i
// of `after` to `after_body` - signed distance of vertex i of `before` to `before_body`|. A fit
// that keeps the garment's relation to the body scores millimetres; a garment left in place on
// a larger body, or thrown away, scores its offset.
struct ClearanceChange {
  double mean = 0, p95 = 0;
};
ClearanceChange MeasureClearanceChange(const mesh::Positions& before,
                                       const SurfaceProbe& before_body,
                                       const mesh::Positions& after,
                                       const SurfaceProbe& after_body);

// Edge stretch of a deformed mesh against its rest mesh (same faces): per unique edge,
// length / rest length.
struct StretchSummary {
  double within_10pct_share = 0;  // share of edges within [0.9, 1.1]
  double min = 0, max = 0;
  int edges = 0;
};
StretchSummary MeasureStretch(const mesh::Positions& rest, const mesh::Positions& deformed,
                              const mesh::Triangles& faces);

// Triangles whose area is below `min_area` (degenerate), and pairs of faces sharing an edge whose
// normals point more than 120 degrees apart (a fold turned over onto itself), counted by faces.
struct FoldSummary {
  int degenerate = 0;
  int folded_faces = 0;
};
FoldSummary MeasureFolds(const mesh::Positions& positions, const mesh::Triangles& faces,
                         double min_area);

// A tailor's tape: the section of a surface by the horizontal plane y = height, split into its
// closed loops (by the mesh edges they cross), each loop's 2-D convex-hull perimeter in the
// (x, z) plane (the tape bridges hollows). Loops are returned largest perimeter first.
struct TapeLoop {
  double perimeter = 0;      // convex hull of the loop's points, (x, z)
  Eigen::Vector2d centroid;  // mean of the loop's points, (x, z)
  std::vector<Eigen::Vector2d> points;
  std::vector<std::pair<int, int>> segments;  // into points: one per triangle cut
};
std::vector<TapeLoop> HorizontalSection(const mesh::Positions& positions,
                                        const mesh::Triangles& faces, double height);
// The same in any plane (point, unit normal); loops' points are in the plane's own 2-D frame,
// centroids too, with the origin at `point`.
std::vector<TapeLoop> PlaneSection(const mesh::Positions& positions, const mesh::Triangles& faces,
                                   const Eigen::Vector3d& point, const Eigen::Vector3d& normal);

// The unit normal of the least-squares plane of `points` (the direction of least spread).
Eigen::Vector3d LeastSquaresPlaneNormal(const std::vector<Eigen::Vector3d>& points);

// A tape laid round the body through `point` in the plane of `normal`: the smallest loop of
// the section enclosing the point; 0 when none does.
double TapeAt(const mesh::Positions& positions, const mesh::Triangles& faces,
              const Eigen::Vector3d& point, const Eigen::Vector3d& normal);

// The perimeter of the convex hull of the points of several loops (a tape round two legs).
double HullPerimeterOfLoops(const std::vector<const TapeLoop*>& loops);

// The perimeter of the loop that encloses `around` (in the section's 2-D frame) and is the
// smallest such; 0 when none does.
double GirthAround(const std::vector<TapeLoop>& loops, const Eigen::Vector2d& around);

}  // namespace tryon::testing

#pragma once
// Boundary contours of a flat panel mesh: its border edges (used by one face) chained into
// ordered closed loops, plus arc-length helpers the corner code measures with.

#include <vector>

#include "core/mesh/tri_mesh.h"
#include "core/pattern/pattern.h"

namespace tryon::pattern {

// The border edges of `faces` as closed loops of vertex indices, each in the direction the
// faces traverse them (counter-clockwise faces give a counter-clockwise outer loop). A vertex
// where the border pinches (several border edges leave it) is visited once per pass through it.
// Open chains (only on inconsistent orientation) are returned as they are. Loops are sorted by
// decreasing enclosed |area| (given `positions`), so the outer contour comes first.
std::vector<std::vector<int>> BoundaryLoops(const Points2& positions, const mesh::Triangles& faces);

// Cumulative arc length along a closed loop: s[i] is the length from loop[0] to loop[i];
// s[loop.size()] is the perimeter.
std::vector<double> LoopArcLength(const Points2& positions, const std::vector<int>& loop);

// The point at arc length `s` (taken modulo the perimeter) along the closed loop.
Eigen::Vector2d PointAtArcLength(const Points2& positions, const std::vector<int>& loop,
                                 const std::vector<double>& arc, double s);

// Signed area enclosed by a loop (> 0 counter-clockwise).
double LoopSignedArea(const Points2& positions, const std::vector<int>& loop);

}  // namespace tryon::pattern

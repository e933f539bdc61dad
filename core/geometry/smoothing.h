#pragma once
// Mesh smoothing filters for noisy simulated inputs, with uniform (umbrella) weights: every
// vertex moves towards the plain average of its one-ring neighbours (vertices sharing a face
// edge with it). Vertices with no neighbour (isolated) never move.
//
// Open borders (edges used by one face only) need a rule, because a border vertex's one-ring is
// one-sided and plain averaging pulls the border inwards. `SmoothingBoundary` picks it:
//  - kAlongBoundary (default): a border vertex averages only its border neighbours, so the border
//    is smoothed as a curve (a garment hem keeps its line and stays in its plane; it does not
//    curl towards the interior). A border vertex with other than two border neighbours (a
//    non-manifold or "bow-tie" vertex) stays fixed.
//  - kFixed: border vertices never move (for patches that must keep their outline exactly).
//  - kFree: border vertices average their whole one-ring like interior vertices (trimesh's
//    behaviour: borders shrink inwards).

#include "core/mesh/tri_mesh.h"

namespace tryon::geometry {

enum class SmoothingBoundary { kAlongBoundary, kFixed, kFree };

struct TaubinOptions {
  int iterations = 10;
  double lambda = 0.5;
  double mu = -0.53;  // |mu| > lambda: the pass-band shrink-free filter of Taubin 1995
  SmoothingBoundary boundary = SmoothingBoundary::kAlongBoundary;
};

// Taubin lambda/mu smoothing; returns new positions (same vertex order). One iteration is one
// lambda (shrinking) step followed by one mu (inflating) step.
mesh::Positions TaubinSmooth(const mesh::TriMesh& mesh, const TaubinOptions& options = {});

struct HumphreyOptions {
  int iterations = 10;
  double alpha = 0.1;  // pull towards the original positions
  double beta = 0.5;   // weight of the correction's own value vs its neighbours'
  SmoothingBoundary boundary = SmoothingBoundary::kAlongBoundary;
};

// Vollmer, Mencl and Mueller 1999 "HC" (Humphrey's classes) Laplacian smoothing, which removes
// noise without the shrinkage of plain Laplacian smoothing; trimesh's filter_humphrey.
mesh::Positions HumphreySmooth(const mesh::TriMesh& mesh, const HumphreyOptions& options = {});

struct LaplacianOptions {
  int iterations = 10;
  double lambda = 0.5;  // step towards the neighbour average, in (0, 1]
  SmoothingBoundary boundary = SmoothingBoundary::kAlongBoundary;
};

// Plain (shrinking) uniform Laplacian smoothing, p += lambda * (mean(neighbours) - p): the
// baseline that Taubin and HC improve on.
mesh::Positions LaplacianSmooth(const mesh::TriMesh& mesh, const LaplacianOptions& options = {});

}  // namespace tryon::geometry

#pragma once
// Procedural meshes for the demo, tests and benchmarks. All are counter-clockwise seen from
// outside (for the grid: seen from +Z), with no degenerate triangles. Units are the caller's.

#include "core/mesh/tri_mesh.h"

namespace tryon::geometry {

// A flat nx x ny-cell grid in the z = 0 plane spanning [0, width] x [0, height]:
// (nx + 1) (ny + 1) vertices, 2 nx ny triangles, normal +Z. UVs are (x / width, y / height),
// one per vertex (uv_faces == faces). nx, ny < 1 are treated as 1.
mesh::TriMesh MakeGrid(int nx, int ny, double width, double height);

// An open cylinder (no caps) around the +Y axis from y = 0 to y = length: `around` segments
// round (>= 3) and `along` segments along (>= 1), around (along + 1) vertices, 2 around along
// triangles, normals pointing outwards. Vertex (k, i) sits at angle t = 2 pi k / around with
// x = radius sin t, z = radius cos t (t = 0 faces +Z) and y = length i / along; its index is
// i * around + k. UVs are per wedge with a seam at t = 0: u = k / around in [0, 1] (u = 1 on the
// seam's far side), v = i / along, so there are (around + 1) (along + 1) UVs. Face labels:
// "front" (label 0) for faces whose centre has z > 0 (facing +Z), "back" (label 1) otherwise.
mesh::TriMesh MakeTube(int around, int along, double radius, double length);

// A geodesic sphere centred at the origin: the icosahedron with each triangle split into four
// `subdivisions` times, vertices projected on the sphere. 20 * 4^s faces, 10 * 4^s + 2 vertices.
mesh::TriMesh MakeSubdividedIcosphere(int subdivisions, double radius);

// A closed torus around the +Y axis: `major_segments` segments round the big circle (radius
// `major_radius`) and `minor_segments` round the tube (radius `minor_radius`).
// major_segments * minor_segments vertices, twice as many triangles, no UVs.
mesh::TriMesh MakeTorus(int major_segments, int minor_segments, double major_radius,
                        double minor_radius);

// A closed surface with about `approx_triangles` triangles (within a few percent for counts
// above ~1000) for benchmarks: a torus of major radius 300 and minor radius 100 (think mm, a
// body-sized object) with twice as many segments round the big circle as round the tube.
mesh::TriMesh MakeMeshWithTriangles(int approx_triangles);

}  // namespace tryon::geometry

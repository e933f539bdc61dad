#include "tests/core/correspondence/body_pair.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Count_stop_predicate.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>
#include <gtest/gtest.h>

#include "core/body/body_adaptation.h"
#include "core/body/bvh.h"
#include "core/body/makehuman_template.h"
#include "core/body/morph_target.h"
#include "core/body/skinning.h"
#include "core/geometry/point_index.h"
#include "core/geometry/triangle_index.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::testing {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using SurfaceMesh = CGAL::Surface_mesh<Kernel::Point_3>;

// Edge collapse (CGAL's default Lindstrom-Turk cost and placement) until about `faces` remain.
mesh::TriMesh Decimate(const mesh::TriMesh& in, int faces, const std::string& name) {
  SurfaceMesh sm;
  std::vector<SurfaceMesh::Vertex_index> vertex(in.num_vertices());
  for (int v = 0; v < in.num_vertices(); ++v) {
    vertex[v] = sm.add_vertex({in.positions(v, 0), in.positions(v, 1), in.positions(v, 2)});
  }
  for (int f = 0; f < in.num_faces(); ++f) {
    const auto added =
        sm.add_face(vertex[in.faces(f, 0)], vertex[in.faces(f, 1)], vertex[in.faces(f, 2)]);
    EXPECT_NE(added, SurfaceMesh::null_face()) << "face " << f << " is not manifold";
  }
  // A closed-ish triangle mesh has about 1.5 edges per face.
  CGAL::Surface_mesh_simplification::Count_stop_predicate<SurfaceMesh> stop(
      static_cast<size_t>(1.5 * faces));
  CGAL::Surface_mesh_simplification::edge_collapse(sm, stop);
  sm.collect_garbage();
  mesh::TriMesh out;
  out.name = name;
  out.positions.resize(sm.number_of_vertices(), 3);
  for (SurfaceMesh::Vertex_index v : sm.vertices()) {
    const Kernel::Point_3& p = sm.point(v);
    out.positions.row(static_cast<int>(v)) << p.x(), p.y(), p.z();
  }
  out.faces.resize(sm.number_of_faces(), 3);
  int row = 0;
  for (SurfaceMesh::Face_index f : sm.faces()) {
    int k = 0;
    for (SurfaceMesh::Vertex_index v : CGAL::vertices_around_face(sm.halfedge(f), sm)) {
      out.faces(row, k++) = static_cast<int>(v);
    }
    ++row;
  }
  return out;
}

// Where a decimated vertex lies on its shape's template surface.
struct SurfacePoint {
  int face = 0;
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();
};

std::vector<SurfacePoint> Locate(const mesh::TriMesh& decimated, const mesh::TriMesh& full) {
  const geometry::TriangleIndex index(full.positions, full.faces);
  std::vector<SurfacePoint> out(decimated.num_vertices());
  for (int v = 0; v < decimated.num_vertices(); ++v) {
    const geometry::TriangleIndex::Hit hit = index.Closest(decimated.positions.row(v).transpose());
    out[v] = {hit.face, hit.barycentric};
  }
  return out;
}

body::SkinWeights InterpolateWeights(const body::BodyTemplate& body,
                                     const std::vector<SurfacePoint>& at) {
  std::vector<body::VertexInfluences> influences(at.size());
  for (size_t v = 0; v < at.size(); ++v) {
    for (int k = 0; k < 3; ++k) {
      const int corner = body.mesh.faces(at[v].face, k);
      for (int j = 0; j < body.weights.max_influences(); ++j) {
        const int bone = body.weights.bones(corner, j);
        if (bone >= 0) {
          influences[v].emplace_back(bone, at[v].barycentric[k] * body.weights.weights(corner, j));
        }
      }
    }
  }
  absl::StatusOr<body::SkinWeights> weights =
      body::MakeSkinWeights(influences, body.skeleton.num_bones());
  EXPECT_TRUE(weights.ok()) << weights.status();
  return *std::move(weights);
}

BodyPart PartOfBone(const std::string& name) {
  auto has = [&](const char* s) { return name.find(s) != std::string::npos; };
  if (has("leg") || has("foot") || has("toe")) return BodyPart::kLegs;
  if (has("arm") || has("wrist") || has("finger") || has("thumb") || has("metacarpal") ||
      has("hand")) {
    return BodyPart::kArms;
  }
  if (has("head") || has("neck") || has("jaw") || has("eye") || has("tongue") || has("ear") ||
      has("teeth") || has("oris") || has("levator") || has("temporalis") || has("risorius") ||
      has("special") || has("nose") || has("cheek") || has("brow")) {
    return BodyPart::kHead;
  }
  return BodyPart::kTorso;
}

std::vector<BodyPart> Parts(const body::SkinWeights& weights, const body::BodyTemplate& body) {
  std::vector<BodyPart> parts(weights.bones.rows());
  for (Eigen::Index v = 0; v < weights.bones.rows(); ++v) {
    Eigen::Index best = 0;
    weights.weights.row(v).maxCoeff(&best);
    parts[v] = PartOfBone(body.skeleton.bones()[weights.bones(v, best)].name);
  }
  return parts;
}

// Farthest-point sampling from the highest vertex (the top of the head).
std::vector<int> SpreadVertices(const mesh::Positions& p, int count) {
  std::vector<int> chosen;
  Eigen::Index first = 0;
  p.col(1).maxCoeff(&first);
  chosen.push_back(static_cast<int>(first));
  Eigen::VectorXd nearest = (p.rowwise() - p.row(first)).rowwise().norm();
  while (static_cast<int>(chosen.size()) < count) {
    Eigen::Index next = 0;
    nearest.maxCoeff(&next);
    chosen.push_back(static_cast<int>(next));
    nearest = nearest.cwiseMin((p.rowwise() - p.row(next)).rowwise().norm());
  }
  return chosen;
}

std::unique_ptr<PosedBodyPair> Build() {
  const body::BodyTemplate* body = SharedMakeHumanTemplate();
  const FullBase* base = SharedFullBase();
  if (body == nullptr || base == nullptr) return nullptr;
  auto shape = [&](const std::vector<std::pair<std::string, double>>& targets,
                   const std::string& name) {
    mesh::Positions full = base->mm;
    for (const auto& [file, weight] : targets) {
      auto target = body::ReadMorphTarget(DataPath("makehuman/targets/" + file), full.rows());
      EXPECT_TRUE(target.ok()) << target.status();
      EXPECT_TRUE(body::ApplyMorphTarget(*target, 100.0 * weight, full).ok());  // dm -> mm
    }
    return body::TemplateAtSourcePositions(*body, full, name);
  };
  const mesh::TriMesh source_full =
      shape({{"macrodetails/caucasian-female-young.target", 1.0}}, "female body");
  const mesh::TriMesh target_full = shape({{"macrodetails/caucasian-male-young.target", 1.0},
                                           {"measure/measure-waist-circ-incr.target", 1.0},
                                           {"measure/measure-upperarm-circ-incr.target", 1.0},
                                           {"measure/measure-thigh-circ-incr.target", 1.0}},
                                          "heavier male body");
  auto out = std::make_unique<PosedBodyPair>();
  out->source = Decimate(source_full, 14000, "female body, decimated");
  out->target = Decimate(target_full, 10000, "heavier male body, decimated");
  const std::vector<SurfacePoint> source_at = Locate(out->source, source_full);
  const std::vector<SurfacePoint> target_at = Locate(out->target, target_full);
  const body::SkinWeights source_weights = InterpolateWeights(*body, source_at);
  const body::SkinWeights target_weights = InterpolateWeights(*body, target_at);
  out->target_part = Parts(target_weights, *body);
  out->target_diagonal =
      (out->target.positions.colwise().maxCoeff() - out->target.positions.colwise().minCoeff())
          .norm();

  // Markers: each spread source vertex's template location, found on the target shape.
  const geometry::PointIndex3 target_points(out->target.positions);
  for (int v : SpreadVertices(out->source.positions, 55)) {
    Eigen::Vector3d there = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) {
      there += source_at[v].barycentric[k] *
               target_full.positions.row(target_full.faces(source_at[v].face, k)).transpose();
    }
    out->markers.push_back({v, target_points.Nearest(there)});
  }

  // Poses: each body's own skeleton, the same joint rotations.
  auto binding = body::SkeletonBinding::Create(*body);
  EXPECT_TRUE(binding.ok()) << binding.status();
  auto source_skeleton = binding->Apply(source_full.positions);
  auto target_skeleton = binding->Apply(target_full.positions);
  EXPECT_TRUE(source_skeleton.ok() && target_skeleton.ok());
  auto add = [&](const std::string& file, int frame, const std::string& name) {
    auto bvh = body::ReadBvh(DataPath("makehuman/poses/" + file));
    EXPECT_TRUE(bvh.ok()) << bvh.status();
    if (frame < 0) frame = bvh->num_frames() - 1;
    auto pose = body::PoseFromBvhFrame(*bvh, frame, body->skeleton);
    EXPECT_TRUE(pose.ok()) << pose.status();
    auto source_bones = body::ComputeBoneTransforms(*source_skeleton, pose->pose);
    auto target_bones = body::ComputeBoneTransforms(*target_skeleton, pose->pose);
    EXPECT_TRUE(source_bones.ok() && target_bones.ok());
    auto source_posed = body::SkinPositions(out->source.positions, source_weights, *source_bones);
    auto target_posed = body::SkinPositions(out->target.positions, target_weights, *target_bones);
    EXPECT_TRUE(source_posed.ok() && target_posed.ok());
    out->pose_names.push_back(name);
    out->source_poses.push_back(*std::move(source_posed));
    out->target_poses.push_back(*std::move(target_posed));
  };
  auto walk = body::ReadBvh(DataPath("makehuman/poses/walk1.bvh"));
  EXPECT_TRUE(walk.ok()) << walk.status();
  const int frames = walk.ok() ? walk->num_frames() : 1;
  for (int k = 1; k <= 4; ++k) {
    const int frame = k * frames / 5;
    add("walk1.bvh", frame, "walk1 frame " + std::to_string(frame));
  }
  add("tpose.bvh", -1, "T-pose");
  return out;
}

}  // namespace

const char* BodyPartName(BodyPart part) {
  switch (part) {
    case BodyPart::kTorso:
      return "torso";
    case BodyPart::kArms:
      return "arms";
    case BodyPart::kLegs:
      return "legs";
    case BodyPart::kHead:
      return "head";
  }
  return "?";
}

const PosedBodyPair* SharedPosedBodyPair() {
  static const PosedBodyPair* pair = Build().release();
  return pair;
}

}  // namespace tryon::testing

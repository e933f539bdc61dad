// fuzz_make_seeds DATA_DIR OUT_DIR: writes generated seeds to OUT_DIR/<target>/ for the libFuzzer
// targets (scripts/fuzz.sh runs it, then adds the real files of DATA_DIR as they are):
//   - tiny synthetic meshes in every layout tryon writes (Draco sequential, uncompressed,
//     Edgebreaker, quantized; .glb with and without Draco), so the fuzzers start inside tryon's own
//     decoding paths (vertex ids, uv ids, labels, attributes, metadata), not only at Draco's;
//   - the shared data re-encoded the same way: OBJ files as tryon Draco and .glb, pieces of the
//     big OBJ files (the first faces of base.obj and of the tees, with their groups and UVs), the
//     MakeHuman body template (template_file.h) and its skeleton JSON;
//   - tryon.v1.JobRequest messages wrapping those meshes and the BVH poses.
// Missing data files are skipped with a note: the synthetic seeds are always written.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/body/makehuman_template.h"
#include "core/body/template_file.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/gltf_codec.h"
#include "core/mesh/obj_io.h"
#include "core/mesh/validate.h"
#include "tryon/v1/tryon.pb.h"

namespace tryon::fuzz {
namespace {

namespace fs = std::filesystem;

fs::path out_root;
int written = 0;

void Write(const std::string& target, const std::string& name, const std::string& bytes) {
  const fs::path dir = out_root / target;
  fs::create_directories(dir);
  std::ofstream out(dir / name, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) {
    std::fprintf(stderr, "fuzz_make_seeds: cannot write %s\n", (dir / name).c_str());
    std::exit(1);
  }
  ++written;
}

bool ReadFile(const fs::path& path, std::string* bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "fuzz_make_seeds: skipping %s (missing)\n", path.c_str());
    return false;
  }
  std::ostringstream buffer;
  buffer << in.rdbuf();
  *bytes = buffer.str();
  return true;
}

template <typename T>
bool Ok(const absl::StatusOr<T>& value, const std::string& what) {
  if (value.ok()) return true;
  std::fprintf(stderr, "fuzz_make_seeds: %s: %s\n", what.c_str(),
               value.status().ToString().c_str());
  return false;
}

// Two quads and a triangle with everything a TriMesh can carry: per-wedge UVs with a seam, an
// unused uv, normals, two labels, a vertex attribute, metadata (one value empty), and vertex 6
// used by no face.
mesh::TriMesh Everything() {
  mesh::TriMesh m;
  m.name = "everything";
  m.positions.resize(7, 3);
  m.positions << 0, 0, 0, 10, 0, 0, 10, 10, 0, 0, 10, 0, 20, 0, 1, 20, 10, 1, 5, 5, 5;
  m.faces.resize(5, 3);
  m.faces << 0, 1, 2, 0, 2, 3, 1, 4, 5, 1, 5, 2, 3, 2, 5;
  m.uvs.resize(9, 2);
  m.uvs << 0, 0, 0.5, 0, 0.5, 0.5, 0, 0.5, 1, 0, 1, 0.5, 0.4, 0, 0.4, 0.5, 0.9, 0.9;
  m.uv_faces.resize(5, 3);
  m.uv_faces << 0, 1, 2, 0, 2, 3, 6, 4, 5, 6, 5, 7, 3, 2, 5;
  m.normals = mesh::Positions::Zero(7, 3);
  m.normals.col(2).setOnes();
  m.face_labels = {0, 0, 1, 1, 0};
  m.label_names = {"front", "back"};
  Eigen::MatrixXd weights(7, 2);
  weights << 1, 0, 0.5, 0.5, 0, 1, 0.25, 0.75, 1, 0, 0, 1, 0.5, 0.5;
  m.vertex_attributes["weights"] = weights;
  m.metadata = {{"units", "mm"}, {"source", "fuzz seed"}, {"empty", ""}};
  return m;
}

// The same without the unused vertex (Edgebreaker refuses it) and without labels.
mesh::TriMesh Plain() {
  mesh::TriMesh m;
  m.name = "plain";
  m.positions.resize(4, 3);
  m.positions << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 1;
  m.faces.resize(2, 3);
  m.faces << 0, 1, 2, 0, 2, 3;
  return m;
}

void DracoSeeds(const std::string& target, const std::string& stem, const mesh::TriMesh& m) {
  struct Layout {
    const char* name;
    mesh::DracoEncodeOptions options;
  };
  std::vector<Layout> layouts(4);
  layouts[0].name = "sequential";
  layouts[1].name = "uncompressed";
  layouts[1].options.compress_attributes = false;
  layouts[2].name = "edgebreaker";
  layouts[2].options.sequential = false;
  layouts[3].name = "quantized";
  layouts[3].options.position_quantization_bits = 11;
  layouts[3].options.uv_quantization_bits = 10;
  layouts[3].options.normal_quantization_bits = 8;
  for (const Layout& layout : layouts) {
    auto bytes = mesh::EncodeDraco(m, layout.options);
    if (bytes.ok()) Write(target, stem + "_" + layout.name + ".drc", *bytes);
  }
}

void GlbSeeds(const std::string& stem, const mesh::TriMesh& m) {
  for (bool draco : {true, false}) {
    mesh::GlbOptions options;
    options.draco = draco;
    auto bytes = mesh::EncodeGlb(m, options);
    if (Ok(bytes, "EncodeGlb " + stem)) {
      Write("glb", stem + (draco ? "_draco.glb" : "_plain.glb"), *bytes);
    }
  }
}

// The first `faces` faces of an OBJ and the vertices and uvs they use, renumbered: a piece of a
// big real file with its groups and UVs, small enough to fuzz.
mesh::TriMesh Piece(const mesh::TriMesh& m, int faces) {
  const int nf = std::min(faces, m.num_faces());
  mesh::TriMesh out;
  out.name = m.name + "_piece";
  std::vector<int> vertex(m.num_vertices(), -1), uv(m.uvs.rows(), -1);
  std::vector<int> vertices, uvs;
  out.faces.resize(nf, 3);
  if (m.has_uvs()) out.uv_faces.resize(nf, 3);
  for (int f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      int& v = vertex[m.faces(f, k)];
      if (v < 0) {
        v = static_cast<int>(vertices.size());
        vertices.push_back(m.faces(f, k));
      }
      out.faces(f, k) = v;
      if (m.has_uvs()) {
        int& t = uv[m.uv_faces(f, k)];
        if (t < 0) {
          t = static_cast<int>(uvs.size());
          uvs.push_back(m.uv_faces(f, k));
        }
        out.uv_faces(f, k) = t;
      }
    }
  }
  out.positions.resize(static_cast<Eigen::Index>(vertices.size()), 3);
  for (size_t i = 0; i < vertices.size(); ++i) out.positions.row(i) = m.positions.row(vertices[i]);
  if (m.has_normals()) {
    out.normals.resize(static_cast<Eigen::Index>(vertices.size()), 3);
    for (size_t i = 0; i < vertices.size(); ++i) out.normals.row(i) = m.normals.row(vertices[i]);
  }
  out.uvs.resize(static_cast<Eigen::Index>(uvs.size()), 2);
  for (size_t i = 0; i < uvs.size(); ++i) out.uvs.row(i) = m.uvs.row(uvs[i]);
  if (m.has_face_labels()) {
    // Keep the labels the piece uses, in order of first use.
    std::vector<int> label(m.label_names.size(), -1);
    for (int f = 0; f < nf; ++f) {
      int& l = label[m.face_labels[f]];
      if (l < 0) {
        l = static_cast<int>(out.label_names.size());
        out.label_names.push_back(m.label_names[m.face_labels[f]]);
      }
      out.face_labels.push_back(l);
    }
  }
  return out;
}

// A piece of a template (Piece of its mesh) with the whole skeleton: joint vertex lists keep the
// piece's vertices (renumbered); a joint left without any becomes fixed where it is; skin rows and
// original_vertex_index follow the vertices. The MakeHuman body (1.6 MB) as a ~100 kB seed.
body::BodyTemplate TemplatePiece(const body::BodyTemplate& whole, int faces) {
  body::BodyTemplate out;
  out.mesh = Piece(whole.mesh, faces);
  out.mesh.metadata = whole.mesh.metadata;
  out.metadata = whole.metadata;
  // The piece's vertices, in the order Piece numbered them.
  std::vector<int> old_of_new, new_of_old(whole.mesh.num_vertices(), -1);
  const int nf = std::min(faces, whole.mesh.num_faces());
  for (int f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = whole.mesh.faces(f, k);
      if (new_of_old[v] < 0) {
        new_of_old[v] = static_cast<int>(old_of_new.size());
        old_of_new.push_back(v);
      }
    }
  }
  std::vector<body::Joint> joints = whole.skeleton.joints();
  for (body::Joint& joint : joints) {
    std::vector<int> kept;
    for (int v : joint.vertices) {
      if (v < static_cast<int>(new_of_old.size()) && new_of_old[v] >= 0) {
        kept.push_back(new_of_old[v]);
      }
    }
    if (kept.empty()) joint.offset = joint.position;
    joint.vertices = kept;
  }
  auto skeleton = body::Skeleton::Create(whole.skeleton.bones(), joints);
  if (!Ok(skeleton, "template piece skeleton")) return out;
  out.skeleton = *skeleton;
  (void)out.skeleton.UpdateJoints(out.mesh.positions);
  const int n = static_cast<int>(old_of_new.size());
  const int k_max = whole.weights.max_influences();
  out.weights.bones.resize(n, k_max);
  out.weights.weights.resize(n, k_max);
  for (int v = 0; v < n; ++v) {
    out.weights.bones.row(v) = whole.weights.bones.row(old_of_new[v]);
    out.weights.weights.row(v) = whole.weights.weights.row(old_of_new[v]);
    if (!whole.original_vertex_index.empty()) {
      out.original_vertex_index.push_back(whole.original_vertex_index[old_of_new[v]]);
    }
  }
  return out;
}

// Two triangles, a two-bone skeleton (one fixed joint): tests/core/body/template_file_test.cc's.
body::BodyTemplate SmallTemplate() {
  body::BodyTemplate body;
  body.mesh.name = "small";
  body.mesh.positions.resize(4, 3);
  body.mesh.positions << 0, 0, 0, 1.1, 0, 0, 1.1, 1.3, 0, 0, 1.3, 0.7;
  body.mesh.faces.resize(2, 3);
  body.mesh.faces << 0, 1, 2, 0, 2, 3;
  std::vector<body::Joint> joints(3);
  joints[0].name = "a";
  joints[0].vertices = {0, 3};
  joints[1].name = "b";
  joints[1].vertices = {1, 2};
  joints[1].offset = {0.1, 0.2, 0.3};
  joints[2].name = "fixed";
  joints[2].offset = joints[2].position = {5, 6, 7};
  std::vector<body::Bone> bones(2);
  bones[0].name = "root";
  bones[0].head_joint = 0;
  bones[0].tail_joint = 1;
  bones[0].plane_joints = {0, 1, 2};
  bones[1].name = "tip";
  bones[1].parent = 0;
  bones[1].head_joint = 1;
  bones[1].tail_joint = 2;
  bones[1].roll = 0.3;
  auto skeleton = body::Skeleton::Create(bones, joints);
  if (!Ok(skeleton, "small skeleton")) std::exit(1);
  body.skeleton = *skeleton;
  (void)body.skeleton.UpdateJoints(body.mesh.positions);
  std::vector<body::VertexInfluences> influences = {
      {{0, 1.0}}, {{0, 1.0 / 3.0}, {1, 2.0 / 3.0}}, {{1, 0.1}, {0, 0.9}}, {{1, 1.0}}};
  body.weights = *body::MakeSkinWeights(influences, 2);
  body.original_vertex_index = {10, 11, 12, 20};
  body.metadata = {{"source", "fuzz seed"}, {"empty", ""}};
  return body;
}

// The template's skeleton JSON, as DecodeTemplate finds it in the file's metadata.
// `whole_file`: also the .drc itself (the whole MakeHuman template is too big to fuzz well).
void TemplateSeeds(const std::string& stem, const body::BodyTemplate& body, bool whole_file) {
  auto bytes = body::EncodeTemplate(body);
  if (!Ok(bytes, "EncodeTemplate " + stem)) return;
  if (whole_file) Write("template", stem + ".drc", *bytes);
  auto decoded = mesh::DecodeDraco(*bytes, stem);
  if (!Ok(decoded, "DecodeDraco " + stem)) return;
  const auto it = decoded->metadata.find("tryon.body.skeleton");
  if (it == decoded->metadata.end()) return;
  Write("template_json", stem + ".json", it->second);
  // With a skin after the NUL (fuzz_template_json.cc): bones 0/1, weights summing to 1.
  Write("template_json", stem + "_skin.json",
        it->second + std::string("\0\x01\xff\x02\x00\x00\x01\x80\x02\x7f\x00", 11) +
            std::string("\x01\x40\x02\xc0\x00\x00\x01\xff\x00\x00\x01", 11));
}

void MeshInput(v1::MeshInput* in, const std::string& draco, const mesh::TriMesh* m) {
  in->set_draco(draco);
  if (m != nullptr) {
    in->set_expected_vertices(m->num_vertices());
    in->set_expected_faces(m->num_faces());
  }
}

void RequestSeeds(const std::string& data_dir) {
  const mesh::TriMesh everything = Everything(), plain = Plain();
  const std::string a = *mesh::EncodeDraco(everything), b = *mesh::EncodeDraco(plain);
  {
    v1::JobRequest r;
    v1::TransferJob* t = r.mutable_transfer();
    MeshInput(t->mutable_source_reference(), a, &everything);
    MeshInput(t->add_source_deformed(), a, &everything);
    MeshInput(t->add_source_deformed(), a, nullptr);
    MeshInput(t->mutable_target(), b, &plain);
    t->set_mode(v1::TRANSFER_MODE_MARKERS);
    t->add_markers()->set_source(1);
    r.mutable_output()->set_position_quantization_bits(12);
    r.set_request_id("seed-1");
    Write("request", "transfer_inline.pb", r.SerializeAsString());
    // Patterns, and an asset named twice (one decode, a renamed copy).
    MeshInput(t->mutable_source_pattern(), b, nullptr);
    t->mutable_target_pattern()->set_asset_sha256(std::string(64, 'a'));
    t->mutable_target()->set_asset_sha256(std::string(64, 'a'));
    r.mutable_output()->set_format(v1::MESH_FORMAT_GLB);
    Write("request", "transfer_patterns_assets.pb", r.SerializeAsString());
  }
  {
    v1::JobRequest r;
    v1::FitJob* f = r.mutable_fit();
    MeshInput(f->mutable_reference_body(), b, &plain);
    MeshInput(f->mutable_garment(), a, &everything);
    f->mutable_target_body()->set_asset_sha256(std::string(64, 'b'));
    f->mutable_options()->set_clearance_mm(3);
    Write("request", "fit.pb", r.SerializeAsString());
  }
  for (const char* pose : {"tpose", "walk1"}) {
    std::string bvh;
    if (!ReadFile(fs::path(data_dir) / "makehuman/poses" / (std::string(pose) + ".bvh"), &bvh)) {
      continue;
    }
    v1::JobRequest r;
    v1::AdaptBodyJob* job = r.mutable_adapt_body();
    job->set_gender("female");
    (*job->mutable_measurements())["stature"] = 1650;
    job->mutable_pose()->mutable_bvh()->set_bvh(bvh);
    job->mutable_pose()->mutable_bvh()->set_frame(1);
    v1::SilhouetteLevel* level = job->add_silhouette();
    level->set_name("waist");
    level->set_front_mm(272);
    level->set_side_mm(160);
    Write("request", std::string("adapt_body_") + pose + ".pb", r.SerializeAsString());
  }
  // Real Draco files from elsewhere as a transfer's target.
  for (const char* name :
       {"draco/test_nm.obj.edgebreaker.cl10.2.2.drc", "draco/test_nm.obj.sequential.cl3.2.2.drc",
        "draco/cube_att.drc", "draco/car.drc"}) {
    std::string drc;
    if (!ReadFile(fs::path(data_dir) / name, &drc)) continue;
    v1::JobRequest r;
    v1::TransferJob* t = r.mutable_transfer();
    MeshInput(t->mutable_source_reference(), b, &plain);
    MeshInput(t->add_source_deformed(), b, &plain);
    MeshInput(t->mutable_target(), drc, nullptr);
    Write("request", "transfer_" + fs::path(name).filename().string() + ".pb",
          r.SerializeAsString());
  }
}

int Main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: fuzz_make_seeds DATA_DIR OUT_DIR\n");
    return 2;
  }
  const std::string data_dir = argv[1];
  out_root = argv[2];

  const mesh::TriMesh everything = Everything(), plain = Plain();
  DracoSeeds("draco", "everything", everything);
  DracoSeeds("draco", "plain", plain);
  GlbSeeds("everything", everything);
  GlbSeeds("plain", plain);
  Write("obj", "everything.obj", mesh::FormatObj(everything));

  // The shared OBJ files: small ones whole (re-encoded), big ones in pieces.
  struct Obj {
    const char* path;
    int piece_faces;  // 0: the whole mesh
  };
  const Obj objs[] = {{"draco/test_nm.obj", 0},
                      {"draco/cube_att.obj", 0},
                      {"makehuman/clothes/female_casualsuit01/female_casualsuit01.obj", 0},
                      {"makehuman/base.obj", 400},
                      {"garments/korosteleva2021_tees/tee_0ADQ2LDQJA/tee_0ADQ2LDQJA_sim.obj", 400},
                      {"garments/pattern_generator/bodies/f_smpl_template.obj", 400}};
  for (const Obj& obj : objs) {
    const fs::path path = fs::path(data_dir) / obj.path;
    if (!fs::exists(path)) {
      std::fprintf(stderr, "fuzz_make_seeds: skipping %s (missing)\n", path.c_str());
      continue;
    }
    auto m = mesh::ReadObj(path.string());
    if (!Ok(m, path.string())) continue;
    const std::string stem = path.stem().string();
    const mesh::TriMesh piece = obj.piece_faces > 0 ? Piece(*m, obj.piece_faces) : *m;
    if (obj.piece_faces > 0) Write("obj", stem + "_piece.obj", mesh::FormatObj(piece));
    DracoSeeds("draco", stem, piece);
    GlbSeeds(stem, piece);
  }

  TemplateSeeds("small", SmallTemplate(), /*whole_file=*/true);
  if (fs::exists(fs::path(data_dir) / "makehuman/base.obj")) {
    auto makehuman = body::LoadMakeHumanTemplate((fs::path(data_dir) / "makehuman").string());
    // The whole file is 1.6 MB, beyond libFuzzer's default -max_len (1 MB, which would cut
    // it): its skeleton JSON, and a piece of it as a template file.
    if (Ok(makehuman, "LoadMakeHumanTemplate")) {
      TemplateSeeds("makehuman", *makehuman, /*whole_file=*/false);
      TemplateSeeds("makehuman_piece", TemplatePiece(*makehuman, 300), /*whole_file=*/true);
    }
  } else {
    std::fprintf(stderr, "fuzz_make_seeds: skipping the MakeHuman template (no data)\n");
  }

  RequestSeeds(data_dir);
  std::printf("fuzz_make_seeds: %d seeds in %s\n", written, out_root.c_str());
  return 0;
}

}  // namespace
}  // namespace tryon::fuzz

int main(int argc, char** argv) { return tryon::fuzz::Main(argc, argv); }

#include "client/job_args.h"

#include <glob.h>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/mesh_files.h"
#include "client/pattern_view.h"
#include "core/correspondence/marker_file.h"
#include "core/mesh/draco_codec.h"
#include "core/pattern/vertex_labels.h"
#include "core/util/flag_parser.h"

namespace tryon::client {
namespace {

constexpr char kTransferUsage[] =
    "transfer: Sumner-Popovic deformation transfer. Moves the deformation source-ref ->\n"
    "source-deformed (a pose, sculpted wrinkles) onto target; the result keeps the target's\n"
    "vertex order and count. One result per --source-deformed (repeat it, or give a quoted glob\n"
    "such as 'poses/*.obj'); -o out.obj writes out.obj (or out_0.obj, out_1.obj, ...); -o\n"
    "out.glb asks the server for glTF 2.0 binaries for the web (--plain-glb: uncompressed).\n"
    "How source and target correspond (--mode, default auto):\n"
    "  same-topology  vertex i is vertex i (sizes graded from one mesh, bodies of one template);\n"
    "                 auto picks it when the meshes share topology and no markers/patterns come\n"
    "  pattern        garments with sewing patterns: panel labels (OBJ `g` groups, or per-vertex\n"
    "                 --source-labels/--target-labels files) and UVs give markers, non-rigid ICP\n"
    "                 makes them dense; patterns are the UV charts unless --source-pattern/\n"
    "                 --target-pattern give them; --merge-* / --split-* reshape panels\n"
    "  markers        any two meshes: --markers FILE, one 'source_index target_index' pair per\n"
    "                 line (0-based, # comments); auto picks it for markers without patterns\n"
    "The pattern and markers modes lay the source onto the target by Sumner & Popovic's\n"
    "non-rigid ICP; --icp-* steer it (defaults: the paper's weights and schedule; fourth vertices\n"
    "as unknowns in markers mode, lagged in pattern mode, see docs/ALGORITHMS.md). A result whose\n"
    "correspondence leaves over 1% of a mesh's triangles unmatched carries a warning;\n"
    "--correspondence-view FILE.obj writes the correspondence the job used, to look at.\n"
    "\n"
    "  tryon run transfer --source-ref S.obj --source-deformed S_posed.obj --target T.obj -o "
    "out.obj\n"
    "  tryon run transfer --source-ref teeA.obj --source-labels teeA_seg.txt --source-deformed \\\n"
    "      teeA_posed.obj --target teeB.obj --target-labels teeB_seg.txt --pattern-view "
    "view.obj -o teeB_posed.obj\n"
    "  tryon run transfer --markers pairs.txt --source-ref A.obj --source-deformed 'A_*.obj' "
    "--target B.obj -o B.obj\n";

constexpr char kAdaptUsage[] =
    "adapt-body: a template body adapted to measurements (ANSUR II names, mm); the measurements\n"
    "not given are predicted from the ANSUR II survey.\n"
    "\n"
    "  tryon run adapt-body --gender female --measure stature=1650 --measure "
    "waistcircumference=780\n"
    "\n"
    "The waist, chest and hip are taken where ANSUR II takes them: horizontally at the\n"
    "waistheightomphalion, chestheight and buttockheight given (--measure) or predicted. The "
    "table\n"
    "printed lists first what the body carries: each value asked, its source, and what the body\n"
    "measures (for a girth, at which height above the floor); then the survey's other "
    "predictions.\n"
    "\n"
    "Optionally the body is then refined to the customer's silhouette (front and side widths, mm,\n"
    "arms left out; below the crotch both legs together). --silhouette FILE takes one level a\n"
    "line, `#` starting a comment:\n"
    "    # height_mm (above the floor) or a named level, front_mm, side_mm\n"
    "    waist 272 160\n"
    "    900   330 205\n"
    "Named levels: chest, underbust, waist, hip, thigh (found on the adapted body). Levels by\n"
    "height must increase; all lie between the knee and the neck's base. --silhouette-level\n"
    "LEVEL=FRONT:SIDE adds one level (e.g. --silhouette-level hip=370:240).\n";

constexpr char kFitUsage[] =
    "fit: a garment draped on a reference body moved onto a target body of another shape, pose\n"
    "or mesh, at its real size (it is not resized): bodies segmented into torso, arms and legs,\n"
    "matched, the garment carried along, then smoothed, pushed out of the body and relaxed at\n"
    "its rest lengths; folds and tears left over are re-solved from their surroundings (repair).\n"
    "Bodies and garment in millimetres, Y up, facing +Z. The result keeps the garment's\n"
    "vertex order and count; its quality figures say how much is inside the body, how\n"
    "stretched and how folded (flipped_triangles) it is.\n"
    "\n"
    "  tryon run fit --ref-body A.obj --garment G.obj --target-body B.obj -o out.obj\n";

// A mesh flag's value: `asset:SHA` is sent as a reference; a file is loaded here (with its
// per-vertex panel labels when `labels` names a labels file).
struct MeshSpec {
  std::string spec;
  bool is_asset = false;
  mesh::TriMesh mesh;  // loaded file
};

absl::StatusOr<MeshSpec> LoadSpec(const std::string& spec, const std::string& flag,
                                  const std::string& labels = "") {
  if (spec.empty()) return absl::InvalidArgumentError(absl::StrCat("--", flag, " is required"));
  MeshSpec out;
  out.spec = spec;
  if (absl::StartsWith(spec, "asset:")) {
    if (!labels.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("--", flag, " is an asset: its labels must be in the asset itself"));
    }
    out.is_asset = true;
    return out;
  }
  auto mesh = LoadMesh(spec);
  if (!mesh.ok()) return mesh.status();
  out.mesh = *std::move(mesh);
  if (!labels.empty()) {
    auto vertex_labels = pattern::ReadVertexLabels(labels);
    if (!vertex_labels.ok()) return vertex_labels.status();
    if (absl::Status s = pattern::ApplyVertexLabels(*vertex_labels, &out.mesh); !s.ok()) return s;
  }
  return out;
}

absl::Status SetInput(const MeshSpec& spec, v1::MeshInput* input) {
  if (spec.is_asset) {
    input->set_asset_sha256(spec.spec.substr(6));
    return absl::OkStatus();
  }
  auto bytes = mesh::EncodeDraco(spec.mesh);  // lossless, sequential: the order survives
  if (!bytes.ok()) return bytes.status();
  input->set_draco(*std::move(bytes));
  input->set_expected_vertices(spec.mesh.num_vertices());
  input->set_expected_faces(spec.mesh.num_faces());
  return absl::OkStatus();
}

absl::Status SetMesh(const std::string& spec, const std::string& flag, v1::MeshInput* input) {
  auto loaded = LoadSpec(spec, flag);
  if (!loaded.ok()) return loaded.status();
  return SetInput(*loaded, input);
}

// --source-deformed values: files, assets, or globs (expanded in name order).
absl::StatusOr<std::vector<std::string>> ExpandPoses(const std::vector<std::string>& flags) {
  std::vector<std::string> out;
  for (const std::string& f : flags) {
    if (absl::StartsWith(f, "asset:") || f.find_first_of("*?[") == std::string::npos) {
      out.push_back(f);
      continue;
    }
    glob_t g{};
    const int rc = glob(f.c_str(), 0, nullptr, &g);
    if (rc == 0) {
      for (size_t i = 0; i < g.gl_pathc; ++i) out.emplace_back(g.gl_pathv[i]);
    }
    globfree(&g);
    if (rc != 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("--source-deformed '", f, "' matches no file"));
    }
  }
  return out;
}

// "lfsleeve+lbsleeve=lsleeve" -> a merge.
absl::Status AddMerge(const std::string& flag, const std::string& value,
                      std::vector<pattern::PanelMerge>* out) {
  const size_t eq = value.find('=');
  pattern::PanelMerge merge;
  if (eq != std::string::npos) {
    for (absl::string_view m : absl::StrSplit(value.substr(0, eq), '+')) {
      if (!m.empty()) merge.members.emplace_back(m);
    }
    merge.merged_label = value.substr(eq + 1);
  }
  if (merge.members.size() < 2 || merge.merged_label.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--", flag, " '", value, "' is not A+B[+...]=MERGED (e.g. lfsleeve+lbsleeve=lsleeve)"));
  }
  out->push_back(std::move(merge));
  return absl::OkStatus();
}

// "front=top/bottom" or "front@0.4=top/bottom": a horizontal cut at that normalised height.
absl::Status AddSplit(const std::string& flag, const std::string& value,
                      std::vector<pattern::PanelSplit>* out) {
  const size_t eq = value.find('=');
  const size_t slash = value.find('/', eq == std::string::npos ? 0 : eq);
  pattern::PanelSplit split;
  bool ok = eq != std::string::npos && slash != std::string::npos;
  if (ok) {
    std::string label = value.substr(0, eq);
    if (const size_t at = label.find('@'); at != std::string::npos) {
      ok = absl::SimpleAtod(label.substr(at + 1), &split.point.y());
      label = label.substr(0, at);
    }
    split.label = label;
    split.positive_label = value.substr(eq + 1, slash - eq - 1);
    split.negative_label = value.substr(slash + 1);
    ok = ok && !split.label.empty() && !split.positive_label.empty() &&
         !split.negative_label.empty();
  }
  if (!ok) {
    return absl::InvalidArgumentError(
        absl::StrCat("--", flag, " '", value,
                     "' is not LABEL[@HEIGHT]=ABOVE/BELOW (e.g. dress@0.6=bodice/skirt; HEIGHT is "
                     "0..1 of the panel's height, default 0.5)"));
  }
  out->push_back(std::move(split));
  return absl::OkStatus();
}

void MergesToProto(const std::vector<pattern::PanelMerge>& merges,
                   google::protobuf::RepeatedPtrField<v1::PanelMerge>* out) {
  for (const pattern::PanelMerge& m : merges) {
    v1::PanelMerge* merge = out->Add();
    for (const std::string& member : m.members) merge->add_members(member);
    merge->set_merged_label(m.merged_label);
  }
}

void SplitsToProto(const std::vector<pattern::PanelSplit>& splits,
                   google::protobuf::RepeatedPtrField<v1::PanelSplit>* out) {
  for (const pattern::PanelSplit& s : splits) {
    v1::PanelSplit* split = out->Add();
    split->set_label(s.label);
    split->set_point_x(s.point.x());
    split->set_point_y(s.point.y());
    split->set_normal_x(s.normal.x());
    split->set_normal_y(s.normal.y());
    split->set_positive_label(s.positive_label);
    split->set_negative_label(s.negative_label);
  }
}

void AddCommon(util::FlagParser& p, JobArgs& args, int* bits, int64_t* timeout_ms,
               std::string* tag) {
  p.AddString("output", &args.output,
              "result file: .obj, .drc (lossless, vertex order kept) or .glb (glTF 2.0 for the "
              "web: metres, a primitive per panel, Draco-compressed, the job's figures in extras)");
  p.Alias("o", "output");
  p.AddBool("plain-glb", &args.plain_glb,
            "with -o FILE.glb: plain glTF accessors instead of Draco compression");
  p.AddInt("quantization-bits", bits, "result position quantization (0 = lossless)");
  p.AddInt64("job-timeout-ms", timeout_ms, "server-side job deadline (0 = the call's deadline)");
  p.AddString("tag", tag, "free text echoed in the server's logs");
  p.AddString("request-id", &args.request_id,
              "idempotency key (run and submit set a fresh one; a retry with the same key and "
              "request gets the job it made, another request ALREADY_EXISTS)");
}

absl::Status ApplyCommon(JobArgs& args, int bits, int64_t timeout_ms, const std::string& tag) {
  const bool glb = absl::EndsWithIgnoreCase(args.output, ".glb");
  if (args.plain_glb && !glb) {
    return absl::InvalidArgumentError("--plain-glb is for a .glb result: give -o FILE.glb");
  }
  if (glb && args.request.output().raw_positions()) {
    return absl::InvalidArgumentError("--raw-result writes .obj or .drc, not .glb");
  }
  if (glb) {
    args.request.mutable_output()->set_format(v1::MESH_FORMAT_GLB);
    args.request.mutable_output()->set_glb_uncompressed(args.plain_glb);
  }
  args.request.mutable_output()->set_position_quantization_bits(bits);
  args.request.set_timeout_ms(timeout_ms);
  args.request.set_client_tag(tag);
  args.request.set_request_id(args.request_id);
  return absl::OkStatus();
}

absl::StatusOr<JobArgs> ParseTransfer(const std::vector<std::string>& rest) {
  JobArgs args;
  std::string source_ref, target, smoothing = "default", mode = "auto";
  std::string source_labels, target_labels, source_pattern, target_pattern, markers_file;
  std::string pattern_view;
  std::vector<std::string> pose_flags, source_merges, target_merges, source_splits, target_splits;
  int iterations = 0, bits = 0;
  int64_t timeout_ms = 0;
  std::string tag;
  std::string fourth_vertices = "auto";
  double identity_weight = 0, smoothness_weight = 0, closest_start = 0, closest_end = 0;
  int icp_steps = 0, icp_iterations = 0;
  util::FlagParser p(kTransferUsage);
  p.AddString("source-ref", &source_ref, "source in its reference pose (.obj/.drc/asset:SHA)");
  p.AddRepeated("source-deformed", &pose_flags,
                "source deformed (same topology as --source-ref); repeat it or give a glob");
  p.AddString("target", &target, "target mesh to deform");
  p.AddString("mode", &mode, "auto, same-topology, pattern or markers");
  p.AddString("markers", &markers_file, "marker pairs file: 'source_index target_index' a line");
  p.AddString("source-labels", &source_labels,
              "per-vertex panel labels of --source-ref, one a line (e.g. *_segmentation.txt)");
  p.AddString("target-labels", &target_labels, "per-vertex panel labels of --target");
  p.AddString("source-pattern", &source_pattern, "sewing pattern of the source (2D mesh)");
  p.AddString("target-pattern", &target_pattern, "sewing pattern of the target (2D mesh)");
  p.AddRepeated("merge-source", &source_merges, "A+B=MERGED: join source panels");
  p.AddRepeated("merge-target", &target_merges, "A+B=MERGED: join target panels");
  p.AddRepeated("split-source", &source_splits, "LABEL[@H]=ABOVE/BELOW: cut a source panel");
  p.AddRepeated("split-target", &target_splits, "LABEL[@H]=ABOVE/BELOW: cut a target panel");
  p.AddString("pattern-view", &pattern_view,
              "write the pattern correspondence as an OBJ to look at (computed here)");
  p.AddString("correspondence-view", &args.correspondence_view,
              "write the correspondence the job used as an OBJ: the target, the source laid onto "
              "it by the ICP, lines between paired triangles (pattern and markers modes)");
  p.AddString("smoothing", &smoothing,
              "default (none; humphrey in pattern mode), none, taubin or humphrey");
  p.AddInt("smoothing-iterations", &iterations, "smoothing iterations (0 = default 10)");
  p.AddString("icp-fourth-vertices", &fourth_vertices,
              "auto, unknowns (Sumner's minimiser) or lagged (faster, for dense markers)");
  p.AddDouble("icp-identity-weight", &identity_weight, "wi (0 = default 0.001)");
  p.AddDouble("icp-smoothness-weight", &smoothness_weight, "ws (0 = default 1)");
  p.AddDouble("icp-closest-start", &closest_start, "wc at the first step (0 = default 1)");
  p.AddDouble("icp-closest-end", &closest_end, "wc at the last step (0 = default 5000)");
  p.AddInt("icp-steps", &icp_steps, "wc steps (0 = default 4)");
  p.AddInt("icp-iterations", &icp_iterations, "closest-point iterations per step (0 = default 3)");
  bool raw_result = false;
  p.AddBool("raw-result", &raw_result,
            "results as raw float32 positions, rebuilt here on --target's topology (no Draco "
            "encode on the server, fewer bytes; lossless; --target must be a file)");
  AddCommon(p, args, &bits, &timeout_ms, &tag);
  if (absl::Status s = p.Parse(rest); !s.ok()) return s;
  if (p.help_requested()) return absl::NotFoundError(p.Help());
  if (pose_flags.empty()) return absl::InvalidArgumentError("--source-deformed is required");
  auto poses = ExpandPoses(pose_flags);
  if (!poses.ok()) return poses.status();
  v1::TransferJob* job = args.request.mutable_transfer();

  auto source = LoadSpec(source_ref, "source-ref", source_labels);
  if (!source.ok()) return source.status();
  auto target_spec = LoadSpec(target, "target", target_labels);
  if (!target_spec.ok()) return target_spec.status();
  if (absl::Status s = SetInput(*source, job->mutable_source_reference()); !s.ok()) return s;
  args.inputs.emplace_back("source_reference", source_ref);
  for (size_t i = 0; i < poses->size(); ++i) {
    const std::string& pose = (*poses)[i];
    if (absl::Status s = SetMesh(pose, "source-deformed", job->add_source_deformed()); !s.ok())
      return s;
    args.inputs.emplace_back(
        poses->size() == 1 ? "source_deformed" : absl::StrCat("source_deformed[", i, "]"), pose);
  }
  if (absl::Status s = SetInput(*target_spec, job->mutable_target()); !s.ok()) return s;
  args.inputs.emplace_back("target", target);
  if (raw_result) {
    if (target_spec->is_asset) {
      return absl::InvalidArgumentError(
          "--raw-result rebuilds the results on --target: give it as a file, not an asset");
    }
    if (bits != 0) {
      return absl::InvalidArgumentError(
          "--raw-result is lossless float32: drop --quantization-bits");
    }
    args.request.mutable_output()->set_raw_positions(true);
    args.raw_base = std::make_shared<const mesh::TriMesh>(std::move(target_spec->mesh));
  }
  if (!source_pattern.empty()) {
    if (absl::Status s = SetMesh(source_pattern, "source-pattern", job->mutable_source_pattern());
        !s.ok())
      return s;
    args.inputs.emplace_back("source_pattern", source_pattern);
  }
  if (!target_pattern.empty()) {
    if (absl::Status s = SetMesh(target_pattern, "target-pattern", job->mutable_target_pattern());
        !s.ok())
      return s;
    args.inputs.emplace_back("target_pattern", target_pattern);
  }
  if (!markers_file.empty()) {
    auto text = ReadFileBytes(markers_file);
    if (!text.ok()) return text.status();
    auto markers = correspondence::ParseMarkerFile(*text, markers_file);
    if (!markers.ok()) return markers.status();
    for (const correspondence::Marker& m : *markers) {
      v1::Marker* out = job->add_markers();
      out->set_source(m.source);
      out->set_target(m.target);
    }
  }
  pattern::PairingOptions pairing;
  for (const std::string& v : source_merges) {
    if (absl::Status s = AddMerge("merge-source", v, &pairing.source_merges); !s.ok()) return s;
  }
  for (const std::string& v : target_merges) {
    if (absl::Status s = AddMerge("merge-target", v, &pairing.target_merges); !s.ok()) return s;
  }
  for (const std::string& v : source_splits) {
    if (absl::Status s = AddSplit("split-source", v, &pairing.source_splits); !s.ok()) return s;
  }
  for (const std::string& v : target_splits) {
    if (absl::Status s = AddSplit("split-target", v, &pairing.target_splits); !s.ok()) return s;
  }
  MergesToProto(pairing.source_merges, job->mutable_pattern()->mutable_source_merges());
  MergesToProto(pairing.target_merges, job->mutable_pattern()->mutable_target_merges());
  SplitsToProto(pairing.source_splits, job->mutable_pattern()->mutable_source_splits());
  SplitsToProto(pairing.target_splits, job->mutable_pattern()->mutable_target_splits());
  if (mode == "auto") {
    job->set_mode(v1::TRANSFER_MODE_AUTO);
  } else if (mode == "same-topology") {
    job->set_mode(v1::TRANSFER_MODE_SAME_TOPOLOGY);
  } else if (mode == "pattern") {
    job->set_mode(v1::TRANSFER_MODE_PATTERN);
  } else if (mode == "markers") {
    job->set_mode(v1::TRANSFER_MODE_MARKERS);
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat("--mode '", mode, "' is not auto, same-topology, pattern or markers"));
  }
  if (smoothing == "taubin") {
    job->mutable_options()->set_smoothing(v1::SMOOTHING_TAUBIN);
  } else if (smoothing == "humphrey") {
    job->mutable_options()->set_smoothing(v1::SMOOTHING_HUMPHREY);
  } else if (smoothing == "none") {
    job->mutable_options()->set_smoothing(v1::SMOOTHING_NONE);
  } else if (smoothing != "default") {
    return absl::InvalidArgumentError(
        absl::StrCat("--smoothing '", smoothing, "' is not default, none, taubin or humphrey"));
  }
  job->mutable_options()->set_smoothing_iterations(iterations);
  v1::IcpOptions* icp = job->mutable_icp();
  if (fourth_vertices == "unknowns") {
    icp->set_fourth_vertices(v1::FOURTH_VERTICES_UNKNOWNS);
  } else if (fourth_vertices == "lagged") {
    icp->set_fourth_vertices(v1::FOURTH_VERTICES_LAGGED);
  } else if (fourth_vertices != "auto") {
    return absl::InvalidArgumentError(absl::StrCat("--icp-fourth-vertices '", fourth_vertices,
                                                   "' is not auto, unknowns or lagged"));
  }
  icp->set_identity_weight(identity_weight);
  icp->set_smoothness_weight(smoothness_weight);
  icp->set_closest_weight_start(closest_start);
  icp->set_closest_weight_end(closest_end);
  icp->set_closest_weight_steps(icp_steps);
  icp->set_iterations_per_step(icp_iterations);
  if (!args.correspondence_view.empty()) {
    if (!absl::EndsWithIgnoreCase(args.correspondence_view, ".obj")) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--correspondence-view '", args.correspondence_view, "': give a file ending in .obj"));
    }
    job->set_correspondence_view(true);
    if (!target_spec->is_asset) {
      // --raw-result has moved the loaded target into raw_base already.
      args.view_target = args.raw_base != nullptr
                             ? args.raw_base
                             : std::make_shared<const mesh::TriMesh>(target_spec->mesh);
    }
  }
  if (!pattern_view.empty()) {
    if (source->is_asset || target_spec->is_asset) {
      return absl::InvalidArgumentError(
          "--pattern-view is computed on this machine: give --source-ref and --target as files");
    }
    const mesh::TriMesh& target_mesh =
        args.raw_base != nullptr ? *args.raw_base : target_spec->mesh;
    if (absl::Status s = WritePatternView(source->mesh, target_mesh, source_pattern, target_pattern,
                                          pairing, pattern_view);
        !s.ok())
      return s;
  }
  if (absl::Status s = ApplyCommon(args, bits, timeout_ms, tag); !s.ok()) return s;
  return args;
}

// One silhouette level from "LEVEL FRONT SIDE" fields: LEVEL is a height in mm or a name.
absl::Status AddSilhouetteLevel(const std::string& level, const std::string& front,
                                const std::string& side, const std::string& where,
                                v1::AdaptBodyJob* job) {
  v1::SilhouetteLevel* out = job->add_silhouette();
  double height = 0, front_mm = 0, side_mm = 0;
  if (absl::SimpleAtod(level, &height)) {
    out->set_height_mm(height);
  } else {
    out->set_name(level);
  }
  if (!absl::SimpleAtod(front, &front_mm) || !absl::SimpleAtod(side, &side_mm)) {
    return absl::InvalidArgumentError(
        absl::StrCat(where, ": the front and side widths must be numbers (mm), got '", front,
                     "' and '", side, "'"));
  }
  out->set_front_mm(front_mm);
  out->set_side_mm(side_mm);
  return absl::OkStatus();
}

// A silhouette file: one "LEVEL FRONT SIDE" a line (blanks, tabs or commas between), `#` comments.
absl::Status ParseSilhouetteFile(const std::string& path, v1::AdaptBodyJob* job) {
  auto text = ReadFileBytes(path);
  if (!text.ok()) return text.status();
  int line_number = 0;
  for (absl::string_view line : absl::StrSplit(*text, '\n')) {
    ++line_number;
    if (const size_t hash = line.find('#'); hash != absl::string_view::npos) {
      line = line.substr(0, hash);
    }
    const std::vector<std::string> fields =
        absl::StrSplit(line, absl::ByAnyChar(" \t,\r"), absl::SkipEmpty());
    if (fields.empty()) continue;
    const std::string where = absl::StrCat("--silhouette ", path, " line ", line_number);
    if (fields.size() != 3) {
      return absl::InvalidArgumentError(absl::StrCat(
          where, ": expected 'LEVEL FRONT_MM SIDE_MM' (LEVEL a height in mm or a name), got ",
          fields.size(), " fields"));
    }
    if (absl::Status s = AddSilhouetteLevel(fields[0], fields[1], fields[2], where, job); !s.ok())
      return s;
  }
  if (job->silhouette_size() == 0) {
    return absl::InvalidArgumentError(absl::StrCat("--silhouette ", path, " holds no level"));
  }
  return absl::OkStatus();
}

absl::StatusOr<JobArgs> ParseAdaptBody(const std::vector<std::string>& rest) {
  JobArgs args;
  std::string gender, template_name, pose_file;
  std::vector<std::string> measures, silhouette_levels;
  std::string silhouette_file;
  int bits = 0, frame = 0;
  int64_t timeout_ms = 0;
  std::string tag;
  util::FlagParser p(kAdaptUsage);
  p.AddString("gender", &gender, "female or male");
  p.AddString("template", &template_name, "template name (default: the server's first)");
  p.AddRepeated("measure", &measures, "NAME=MILLIMETRES, an ANSUR II column name");
  p.AddString("pose", &pose_file, "BVH file to pose the body with");
  p.AddInt("frame", &frame, "frame of the BVH file (0-based)");
  p.AddString("silhouette", &silhouette_file,
              "silhouette widths to refine the body to: one 'LEVEL FRONT_MM SIDE_MM' a line");
  p.AddRepeated("silhouette-level", &silhouette_levels,
                "LEVEL=FRONT_MM:SIDE_MM, LEVEL a height in mm or chest/underbust/waist/hip/thigh");
  AddCommon(p, args, &bits, &timeout_ms, &tag);
  if (absl::Status s = p.Parse(rest); !s.ok()) return s;
  if (p.help_requested()) return absl::NotFoundError(p.Help());
  v1::AdaptBodyJob* job = args.request.mutable_adapt_body();
  job->set_gender(gender);
  job->set_template_name(template_name);
  if (absl::Status s = ParseMeasures(measures, job->mutable_measurements()); !s.ok()) return s;
  if (!silhouette_file.empty()) {
    if (absl::Status s = ParseSilhouetteFile(silhouette_file, job); !s.ok()) return s;
  }
  for (const std::string& flag : silhouette_levels) {
    const size_t eq = flag.find('='), colon = flag.find(':', eq == std::string::npos ? 0 : eq);
    if (eq == 0 || eq == std::string::npos || colon == std::string::npos) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--silhouette-level '", flag, "' is not LEVEL=FRONT_MM:SIDE_MM (e.g. waist=272:160)"));
    }
    if (absl::Status s = AddSilhouetteLevel(flag.substr(0, eq), flag.substr(eq + 1, colon - eq - 1),
                                            flag.substr(colon + 1),
                                            absl::StrCat("--silhouette-level '", flag, "'"), job);
        !s.ok())
      return s;
  }
  if (!pose_file.empty()) {
    auto bvh = ReadFileBytes(pose_file);
    if (!bvh.ok()) return bvh.status();
    job->mutable_pose()->mutable_bvh()->set_bvh(*std::move(bvh));
    job->mutable_pose()->mutable_bvh()->set_frame(frame);
  }
  if (absl::Status s = ApplyCommon(args, bits, timeout_ms, tag); !s.ok()) return s;
  return args;
}

absl::StatusOr<JobArgs> ParseFit(const std::vector<std::string>& rest) {
  JobArgs args;
  std::string ref_body, garment, target_body, matching = "size";
  int bits = 0, relaxation_steps = 0, repair_rounds = 0;
  double clearance = 0;
  int64_t timeout_ms = 0;
  std::string tag;
  util::FlagParser p(kFitUsage);
  p.AddString("ref-body", &ref_body, "body the garment is draped on");
  p.AddString("garment", &garment, "the draped garment");
  p.AddString("target-body", &target_body, "body to fit the garment onto");
  p.AddString("matching", &matching,
              "size (default: the garment keeps its lengths) or design (it follows the body's "
              "proportions)");
  p.AddInt("relaxation-steps", &relaxation_steps, "cloth relaxation steps (0 = 30, -1 = none)");
  p.AddDouble("clearance-mm", &clearance, "gap kept between garment and skin (0 = 2 mm)");
  p.AddInt("repair-rounds", &repair_rounds,
           "rounds re-solving folds and tears left after the relaxation (0 = 4, -1 = none)");
  bool glb_with_body = false;
  p.AddBool("glb-with-body", &glb_with_body,
            "with -o FILE.glb: the target body as a second node, to see the garment on it");
  AddCommon(p, args, &bits, &timeout_ms, &tag);
  if (absl::Status s = p.Parse(rest); !s.ok()) return s;
  if (p.help_requested()) return absl::NotFoundError(p.Help());
  v1::FitJob* job = args.request.mutable_fit();
  if (absl::Status s = SetMesh(ref_body, "ref-body", job->mutable_reference_body()); !s.ok())
    return s;
  args.inputs.emplace_back("reference_body", ref_body);
  if (absl::Status s = SetMesh(garment, "garment", job->mutable_garment()); !s.ok()) return s;
  args.inputs.emplace_back("garment", garment);
  if (absl::Status s = SetMesh(target_body, "target-body", job->mutable_target_body()); !s.ok())
    return s;
  args.inputs.emplace_back("target_body", target_body);
  if (matching == "design") {
    job->mutable_options()->set_matching(v1::FIT_MATCHING_DESIGN_PRESERVING);
  } else if (matching != "size") {
    return absl::InvalidArgumentError(
        absl::StrCat("--matching '", matching, "' is not size or design"));
  }
  job->mutable_options()->set_relaxation_steps(relaxation_steps);
  job->mutable_options()->set_clearance_mm(clearance);
  job->mutable_options()->set_repair_rounds(repair_rounds);
  if (absl::Status s = ApplyCommon(args, bits, timeout_ms, tag); !s.ok()) return s;
  if (glb_with_body) {
    if (args.request.output().format() != v1::MESH_FORMAT_GLB) {
      return absl::InvalidArgumentError("--glb-with-body is for a .glb result: give -o FILE.glb");
    }
    args.request.mutable_output()->set_glb_with_body(true);
  }
  return args;
}

}  // namespace

absl::StatusOr<JobArgs> ParseJobArgs(const std::vector<std::string>& args) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    return absl::NotFoundError(JobArgsHelp());
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "transfer") return ParseTransfer(rest);
  if (args[0] == "adapt-body" || args[0] == "adapt_body") return ParseAdaptBody(rest);
  if (args[0] == "fit") return ParseFit(rest);
  return absl::InvalidArgumentError(
      absl::StrCat("unknown job type '", args[0], "' (transfer, adapt-body or fit)"));
}

absl::Status ParseMeasures(const std::vector<std::string>& flags,
                           google::protobuf::Map<std::string, double>* out) {
  for (const std::string& m : flags) {
    const size_t eq = m.find('=');
    double value = 0;
    if (eq == 0 || eq == std::string::npos || !absl::SimpleAtod(m.substr(eq + 1), &value)) {
      return absl::InvalidArgumentError(
          absl::StrCat("--measure '", m, "' is not NAME=VALUE (e.g. stature=1650)"));
    }
    (*out)[m.substr(0, eq)] = value;
  }
  return absl::OkStatus();
}

std::string JobArgsHelp() {
  return absl::StrCat("Job types (each takes --help):\n\n", kTransferUsage, "\n", kAdaptUsage, "\n",
                      kFitUsage);
}

}  // namespace tryon::client

#include "client/job_args.h"

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/mesh_files.h"
#include "core/mesh/draco_codec.h"
#include "core/util/flag_parser.h"

namespace tryon::client {
namespace {

constexpr char kTransferUsage[] =
    "transfer: Sumner-Popovic deformation transfer. Moves the deformation source-ref ->\n"
    "source-deformed (a pose, sculpted wrinkles) onto target. Today source and target must share\n"
    "topology (sizes graded from one mesh, bodies from one template). One result per\n"
    "--source-deformed; -o out.obj writes out.obj (or out_0.obj, out_1.obj, ... for several).\n"
    "\n"
    "  tryon run transfer --source-ref S.obj --source-deformed S_posed.obj --target T.obj -o "
    "out.obj\n";

constexpr char kAdaptUsage[] =
    "adapt-body: a template body adapted to measurements (ANSUR II names, mm); the measurements\n"
    "not given are predicted from the ANSUR II survey.\n"
    "\n"
    "  tryon run adapt-body --gender female --measure stature=1650 --measure "
    "waistcircumference=780\n"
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
    "fit: a garment draped on a reference body moved onto a target body. Declared in the API;\n"
    "this server version answers UNIMPLEMENTED.\n"
    "\n"
    "  tryon run fit --ref-body A.obj --garment G.obj --target-body B.obj -o out.obj\n";

absl::Status SetMesh(const std::string& spec, const std::string& flag, v1::MeshInput* input) {
  if (spec.empty()) return absl::InvalidArgumentError(absl::StrCat("--", flag, " is required"));
  if (absl::StartsWith(spec, "asset:")) {
    input->set_asset_sha256(spec.substr(6));
    return absl::OkStatus();
  }
  auto mesh = LoadMesh(spec);
  if (!mesh.ok()) return mesh.status();
  auto bytes = mesh::EncodeDraco(*mesh);  // lossless, sequential: the order survives
  if (!bytes.ok()) return bytes.status();
  input->set_draco(*std::move(bytes));
  input->set_expected_vertices(mesh->num_vertices());
  input->set_expected_faces(mesh->num_faces());
  return absl::OkStatus();
}

void AddCommon(util::FlagParser& p, JobArgs& args, int* bits, int64_t* timeout_ms,
               std::string* tag) {
  p.AddString("output", &args.output, "result file (.obj or .drc)");
  p.Alias("o", "output");
  p.AddInt("quantization-bits", bits, "result position quantization (0 = lossless)");
  p.AddInt64("job-timeout-ms", timeout_ms, "server-side job deadline (0 = the call's deadline)");
  p.AddString("tag", tag, "free text echoed in the server's logs");
}

void ApplyCommon(JobArgs& args, int bits, int64_t timeout_ms, const std::string& tag) {
  args.request.mutable_output()->set_position_quantization_bits(bits);
  args.request.set_timeout_ms(timeout_ms);
  args.request.set_client_tag(tag);
}

absl::StatusOr<JobArgs> ParseTransfer(const std::vector<std::string>& rest) {
  JobArgs args;
  std::string source_ref, target, smoothing = "none";
  std::vector<std::string> poses;
  int iterations = 0, bits = 0;
  int64_t timeout_ms = 0;
  std::string tag;
  util::FlagParser p(kTransferUsage);
  p.AddString("source-ref", &source_ref, "source in its reference pose (.obj/.drc/asset:SHA)");
  p.AddRepeated("source-deformed", &poses, "source deformed (same topology as --source-ref)");
  p.AddString("target", &target, "target mesh to deform");
  p.AddString("smoothing", &smoothing, "none, taubin or humphrey: smooth the references first");
  p.AddInt("smoothing-iterations", &iterations, "smoothing iterations (0 = default 10)");
  AddCommon(p, args, &bits, &timeout_ms, &tag);
  if (absl::Status s = p.Parse(rest); !s.ok()) return s;
  if (p.help_requested()) return absl::NotFoundError(p.Help());
  if (poses.empty()) return absl::InvalidArgumentError("--source-deformed is required");
  v1::TransferJob* job = args.request.mutable_transfer();
  if (absl::Status s = SetMesh(source_ref, "source-ref", job->mutable_source_reference()); !s.ok())
    return s;
  args.inputs.emplace_back("source_reference", source_ref);
  for (size_t i = 0; i < poses.size(); ++i) {
    if (absl::Status s = SetMesh(poses[i], "source-deformed", job->add_source_deformed()); !s.ok())
      return s;
    args.inputs.emplace_back(
        poses.size() == 1 ? "source_deformed" : absl::StrCat("source_deformed[", i, "]"), poses[i]);
  }
  if (absl::Status s = SetMesh(target, "target", job->mutable_target()); !s.ok()) return s;
  args.inputs.emplace_back("target", target);
  if (smoothing == "taubin") {
    job->mutable_options()->set_smoothing(v1::SMOOTHING_TAUBIN);
  } else if (smoothing == "humphrey") {
    job->mutable_options()->set_smoothing(v1::SMOOTHING_HUMPHREY);
  } else if (smoothing != "none") {
    return absl::InvalidArgumentError(
        absl::StrCat("--smoothing '", smoothing, "' is not none, taubin or humphrey"));
  }
  job->mutable_options()->set_smoothing_iterations(iterations);
  ApplyCommon(args, bits, timeout_ms, tag);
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
  ApplyCommon(args, bits, timeout_ms, tag);
  return args;
}

absl::StatusOr<JobArgs> ParseFit(const std::vector<std::string>& rest) {
  JobArgs args;
  std::string ref_body, garment, target_body;
  int bits = 0;
  int64_t timeout_ms = 0;
  std::string tag;
  util::FlagParser p(kFitUsage);
  p.AddString("ref-body", &ref_body, "body the garment is draped on");
  p.AddString("garment", &garment, "the draped garment");
  p.AddString("target-body", &target_body, "body to fit the garment onto");
  AddCommon(p, args, &bits, &timeout_ms, &tag);
  if (absl::Status s = p.Parse(rest); !s.ok()) return s;
  if (p.help_requested()) return absl::NotFoundError(p.Help());
  v1::FitJob* job = args.request.mutable_fit();
  if (absl::Status s = SetMesh(ref_body, "ref-body", job->mutable_reference_body()); !s.ok())
    return s;
  if (absl::Status s = SetMesh(garment, "garment", job->mutable_garment()); !s.ok()) return s;
  if (absl::Status s = SetMesh(target_body, "target-body", job->mutable_target_body()); !s.ok())
    return s;
  ApplyCommon(args, bits, timeout_ms, tag);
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

#include "core/mesh/obj_io.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>
#include <system_error>
#include <unordered_map>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/mesh/validate.h"
#include "core/status_macros.h"

namespace tryon::mesh {
namespace {

bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsBlank(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsBlank(s.back())) s.remove_suffix(1);
  return s;
}

// One corner of an `f` statement: 0-based indices, -1 where absent.
struct Corner {
  int32_t v = -1;
  int32_t vt = -1;
  int32_t vn = -1;
};

class ObjParser {
 public:
  explicit ObjParser(std::string name) { mesh_.name = std::move(name); }

  absl::StatusOr<TriMesh> Parse(std::string_view text) {
    const char* p = text.data();
    const char* const end = p + text.size();
    if (text.substr(0, 3) == "\xEF\xBB\xBF") p += 3;  // a UTF-8 byte order mark
    while (p < end) {
      ++line_number_;
      const char* nl = static_cast<const char*>(std::memchr(p, '\n', end - p));
      const char* line_end = nl != nullptr ? nl : end;
      RETURN_IF_ERROR(ParseLine(std::string_view(p, line_end - p)));
      p = nl != nullptr ? nl + 1 : end;
    }
    return Finish();
  }

 private:
  template <typename... Args>
  absl::Status Error(const Args&... args) const {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh '", mesh_.name, "': line ", line_number_, ": ", args...));
  }

  absl::Status ParseLine(std::string_view line) {
    if (const size_t hash = line.find('#'); hash != std::string_view::npos) {
      line = line.substr(0, hash);
    }
    line = Trim(line);
    if (line.empty()) return absl::OkStatus();
    size_t k = 0;
    while (k < line.size() && !IsBlank(line[k])) ++k;
    const std::string_view keyword = line.substr(0, k);
    const std::string_view rest = Trim(line.substr(k));
    if (keyword == "v") return ParseVertex(rest);
    if (keyword == "vt") return ParseTexCoord(rest);
    if (keyword == "vn") return ParseNormal(rest);
    if (keyword == "f" || keyword == "fo") return ParseFace(rest);
    if (keyword == "g" || keyword == "o") {
      SetGroup(rest);
      return absl::OkStatus();
    }
    // Everything else (mtllib, usemtl, s, l, p, free-form geometry, vendor extensions) is
    // skipped, unless its keyword is not text at all.
    for (char c : keyword) {
      const unsigned char u = static_cast<unsigned char>(c);
      if (u < 0x20 || u >= 0x7f) {
        return Error("not OBJ text (byte 0x", absl::Hex(u, absl::kZeroPad2), ")");
      }
    }
    return absl::OkStatus();
  }

  // Parses up to `max` numbers from `s` into `out`; returns how many, or an error.
  absl::StatusOr<int> ParseNumbers(std::string_view s, double* out, int max, const char* what) {
    const char* p = s.data();
    const char* const end = p + s.size();
    int n = 0;
    while (true) {
      while (p < end && IsBlank(*p)) ++p;
      if (p == end) return n;
      if (n == max) return Error(what, " has more than ", max, " numbers");
      if (*p == '+') ++p;
      const auto [ptr, ec] = std::from_chars(p, end, out[n]);
      if (ec == std::errc::result_out_of_range) {
        // Underflow reads as strtod would (a zero or subnormal); overflow is an error.
        const std::string token(Token(p, end));
        const double value = std::strtod(token.c_str(), nullptr);
        if (std::isinf(value)) {
          return Error(what, " has a number out of range: '", token, "'");
        }
        out[n] = value;
      } else if (ec != std::errc()) {
        return Error(what, " has a malformed number '", Token(p, end), "'");
      }
      if (ptr < end && !IsBlank(*ptr)) {
        return Error(what, " has a malformed number '", Token(p, end), "'");
      }
      p = ptr;
      ++n;
    }
  }

  // The blank-delimited token at `p`, for error messages.
  static absl::string_view Token(const char* p, const char* end) {
    const char* q = p;
    while (q < end && !IsBlank(*q)) ++q;
    return absl::string_view(p, q - p);
  }

  absl::Status ParseVertex(std::string_view rest) {
    double xyz[7];  // x y z, then an optional w or r g b (a), ignored
    ASSIGN_OR_RETURN(const int n, ParseNumbers(rest, xyz, 7, "vertex"));
    if (n < 3) return Error("vertex has ", n, " coordinates, 3 are needed");
    positions_.insert(positions_.end(), xyz, xyz + 3);
    return absl::OkStatus();
  }

  absl::Status ParseTexCoord(std::string_view rest) {
    double uvw[3] = {0.0, 0.0, 0.0};  // v defaults to 0 (OBJ spec); w is ignored
    ASSIGN_OR_RETURN(const int n, ParseNumbers(rest, uvw, 3, "texture coordinate"));
    if (n < 1) return Error("texture coordinate has no numbers");
    uvs_.insert(uvs_.end(), uvw, uvw + 2);
    return absl::OkStatus();
  }

  absl::Status ParseNormal(std::string_view rest) {
    double xyz[3];
    ASSIGN_OR_RETURN(const int n, ParseNumbers(rest, xyz, 3, "normal"));
    if (n != 3) return Error("normal has ", n, " components, 3 are needed");
    normals_.insert(normals_.end(), xyz, xyz + 3);
    return absl::OkStatus();
  }

  // Parses one OBJ index (1-based, or negative = relative to the `count` defined so far) into
  // a 0-based index. `what` names the element ("vertex"), `plural` its plural.
  absl::Status ParseIndex(const char*& p, const char* end, int64_t count, const char* what,
                          const char* plural, int32_t* out) {
    const char* start = p;
    int64_t value = 0;
    const auto [ptr, ec] = std::from_chars(p, end, value);
    if (ec != std::errc()) {
      return Error("face has a malformed ", what, " index in '", Token(start, end), "'");
    }
    p = ptr;
    int64_t index;
    if (value > 0) {
      index = value - 1;
    } else if (value < 0) {
      index = count + value;
    } else {
      return Error("face has ", what, " index 0 (OBJ indices start at 1)");
    }
    if (index < 0 || index >= count) {
      return Error("face has ", what, " index ", value, " out of range (", count, " ",
                   count == 1 ? what : plural, " defined so far)");
    }
    *out = static_cast<int32_t>(index);
    return absl::OkStatus();
  }

  absl::Status ParseFace(std::string_view rest) {
    corners_.clear();
    const char* p = rest.data();
    const char* const end = p + rest.size();
    const int64_t nv = static_cast<int64_t>(positions_.size() / 3);
    const int64_t nt = static_cast<int64_t>(uvs_.size() / 2);
    const int64_t nn = static_cast<int64_t>(normals_.size() / 3);
    while (true) {
      while (p < end && IsBlank(*p)) ++p;
      if (p == end) break;
      const char* start = p;
      Corner c;
      RETURN_IF_ERROR(ParseIndex(p, end, nv, "vertex", "vertices", &c.v));
      if (p < end && *p == '/') {
        ++p;
        if (p < end && *p != '/')
          RETURN_IF_ERROR(
              ParseIndex(p, end, nt, "texture coordinate", "texture coordinates", &c.vt));
        if (p < end && *p == '/') {
          ++p;
          RETURN_IF_ERROR(ParseIndex(p, end, nn, "normal", "normals", &c.vn));
        }
      }
      if (p < end && !IsBlank(*p)) {
        return Error("face has a malformed corner '", Token(start, end), "'");
      }
      corners_.push_back(c);
    }
    if (corners_.size() < 3) {
      return Error("face has ", corners_.size(), " corners, at least 3 are needed");
    }
    const bool has_vt = corners_[0].vt >= 0;
    for (const Corner& c : corners_) {
      if ((c.vt >= 0) != has_vt) {
        return Error("face gives texture coordinates for some corners but not for others");
      }
    }
    if (face_uv_state_ == 0) {
      face_uv_state_ = has_vt ? 1 : -1;
    } else if ((face_uv_state_ > 0) != has_vt) {
      return Error(has_vt ? "face has texture coordinates but earlier faces have none"
                          : "face has no texture coordinates but earlier faces have them");
    }
    if (vertex_normal_.size() < static_cast<size_t>(nv)) vertex_normal_.resize(nv, kUnreferenced);
    for (const Corner& c : corners_) {
      int32_t& state = vertex_normal_[c.v];
      if (c.vn >= 0) {
        if (state < 0) state = c.vn;
      } else if (state == kUnreferenced) {
        state = kNoNormal;
      }
    }
    if (current_label_ < 0) current_label_ = LabelIndex("default");
    // Fan triangulation: (0, i, i + 1).
    for (size_t i = 1; i + 1 < corners_.size(); ++i) {
      const Corner* tri[3] = {&corners_[0], &corners_[i], &corners_[i + 1]};
      for (const Corner* c : tri) {
        faces_.push_back(c->v);
        if (has_vt) uv_faces_.push_back(c->vt);
      }
      face_labels_.push_back(current_label_);
    }
    return absl::OkStatus();
  }

  void SetGroup(std::string_view rest) {
    has_groups_ = true;
    current_label_ = LabelIndex(rest.empty() ? std::string_view("default") : rest);
  }

  int32_t LabelIndex(std::string_view name) {
    auto [it, inserted] =
        label_index_.try_emplace(std::string(name), static_cast<int32_t>(label_names_.size()));
    if (inserted) label_names_.emplace_back(name);
    return it->second;
  }

  absl::StatusOr<TriMesh> Finish() {
    const Eigen::Index nv = static_cast<Eigen::Index>(positions_.size() / 3);
    const Eigen::Index nf = static_cast<Eigen::Index>(faces_.size() / 3);
    mesh_.positions = Eigen::Map<const Positions>(positions_.data(), nv, 3);
    mesh_.faces = Eigen::Map<const Triangles>(faces_.data(), nf, 3);
    if (!uv_faces_.empty()) {
      mesh_.uvs = Eigen::Map<const TexCoords>(uvs_.data(), uvs_.size() / 2, 2);
      mesh_.uv_faces = Eigen::Map<const Triangles>(uv_faces_.data(), nf, 3);
    }
    // Per-vertex normals only when every vertex a face uses has one (its first).
    // Vertices no face uses get a zero normal.
    bool all_normals = !normals_.empty() && nf > 0;
    for (int32_t state : vertex_normal_) {
      if (state == kNoNormal) {
        all_normals = false;
        break;
      }
    }
    if (all_normals) {
      mesh_.normals = Positions::Zero(nv, 3);
      for (size_t v = 0; v < vertex_normal_.size(); ++v) {
        const int32_t state = vertex_normal_[v];
        if (state >= 0) {
          mesh_.normals.row(v) = Eigen::Map<const Eigen::RowVector3d>(&normals_[3 * state]);
        }
      }
    }
    if (has_groups_) {
      mesh_.face_labels = std::move(face_labels_);
      mesh_.label_names = std::move(label_names_);
    }
    return std::move(mesh_);
  }

  static constexpr int32_t kUnreferenced = -1;
  static constexpr int32_t kNoNormal = -2;

  TriMesh mesh_;
  int64_t line_number_ = 0;
  std::vector<double> positions_, uvs_, normals_;
  std::vector<int32_t> faces_, uv_faces_, face_labels_;
  std::vector<Corner> corners_;
  std::vector<int32_t> vertex_normal_;  // per vertex: kUnreferenced, kNoNormal or a vn index
  int face_uv_state_ = 0;               // 0 before the first face, 1 faces have vt, -1 they don't
  bool has_groups_ = false;
  int32_t current_label_ = -1;
  std::vector<std::string> label_names_;
  std::unordered_map<std::string, int32_t> label_index_;
};

void AppendNumber(std::string& out, double x) {
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), x);  // shortest round trip
  out.append(buf, ec == std::errc() ? ptr - buf : 0);
}

void AppendIndex(std::string& out, int64_t i) {
  char buf[24];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), i);
  out.append(buf, ec == std::errc() ? ptr - buf : 0);
}

absl::Status ErrnoStatus(int err, const std::string& what) {
  const std::string message = absl::StrCat(what, ": ", std::strerror(err));
  if (err == ENOENT || err == ENOTDIR) return absl::NotFoundError(message);
  if (err == EACCES || err == EPERM) return absl::PermissionDeniedError(message);
  return absl::InternalError(message);
}

}  // namespace

absl::StatusOr<TriMesh> ParseObj(std::string_view text, std::string name) {
  ObjParser parser(std::move(name));
  return parser.Parse(text);
}

absl::StatusOr<TriMesh> ReadObj(const std::string& path) {
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) return ErrnoStatus(errno, absl::StrCat("cannot open '", path, "'"));
  std::string text;
  char buf[1 << 16];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof(buf), file)) > 0) text.append(buf, n);
  const bool failed = std::ferror(file) != 0;
  const int err = errno;
  std::fclose(file);
  if (failed) return ErrnoStatus(err, absl::StrCat("cannot read '", path, "'"));
  return ParseObj(text, path);
}

std::string FormatObj(const TriMesh& mesh) {
  const Eigen::Index nv = mesh.positions.rows();
  const Eigen::Index nf = mesh.faces.rows();
  const bool uvs = mesh.uv_faces.rows() == nf && nf > 0;
  const bool normals = mesh.normals.rows() == nv && nv > 0;
  const int num_labels = static_cast<int>(mesh.label_names.size());
  // A mesh without faces may still have label names (ParseObj keeps `g` lines no face follows):
  // they are declared below, so the round trip keeps them (found by tests/fuzz/fuzz_obj).
  const bool labels =
      static_cast<Eigen::Index>(mesh.face_labels.size()) == nf && (nf > 0 || num_labels > 0);

  std::string out;
  out.reserve(static_cast<size_t>(nv) * (normals ? 70 : 35) + mesh.uvs.rows() * 25 +
              static_cast<size_t>(nf) * (uvs ? 30 : 20) + 64);
  absl::StrAppend(&out, "# tryon: ", nv, " vertices, ", nf, " triangles\n");

  // ParseObj numbers labels in the order their `g` lines first appear. When the faces do not use
  // the labels in index order (or leave some unused), declare them all up front, in order.
  if (labels) {
    std::vector<char> seen(num_labels, 0);
    int next = 0;
    bool in_order = true;
    for (int32_t l : mesh.face_labels) {
      if (l < 0 || l >= num_labels || seen[l]) continue;
      seen[l] = 1;
      if (l != next) in_order = false;
      ++next;
    }
    if (!in_order || next != num_labels) {
      for (const std::string& name : mesh.label_names) absl::StrAppend(&out, "g ", name, "\n");
    }
  }

  for (Eigen::Index v = 0; v < nv; ++v) {
    out += "v ";
    AppendNumber(out, mesh.positions(v, 0));
    out += ' ';
    AppendNumber(out, mesh.positions(v, 1));
    out += ' ';
    AppendNumber(out, mesh.positions(v, 2));
    out += '\n';
  }
  if (uvs) {
    for (Eigen::Index t = 0; t < mesh.uvs.rows(); ++t) {
      out += "vt ";
      AppendNumber(out, mesh.uvs(t, 0));
      out += ' ';
      AppendNumber(out, mesh.uvs(t, 1));
      out += '\n';
    }
  }
  if (normals) {
    for (Eigen::Index v = 0; v < nv; ++v) {
      out += "vn ";
      AppendNumber(out, mesh.normals(v, 0));
      out += ' ';
      AppendNumber(out, mesh.normals(v, 1));
      out += ' ';
      AppendNumber(out, mesh.normals(v, 2));
      out += '\n';
    }
  }
  int32_t current_label = -1;
  for (Eigen::Index f = 0; f < nf; ++f) {
    if (labels) {
      const int32_t l = mesh.face_labels[f];
      if (l != current_label && l >= 0 && l < num_labels) {
        absl::StrAppend(&out, "g ", mesh.label_names[l], "\n");
        current_label = l;
      }
    }
    out += 'f';
    for (int k = 0; k < 3; ++k) {
      out += ' ';
      const int64_t v = static_cast<int64_t>(mesh.faces(f, k)) + 1;
      AppendIndex(out, v);
      if (uvs || normals) {
        out += '/';
        if (uvs) AppendIndex(out, static_cast<int64_t>(mesh.uv_faces(f, k)) + 1);
        if (normals) {
          out += '/';
          AppendIndex(out, v);
        }
      }
    }
    out += '\n';
  }
  return out;
}

absl::Status WriteObj(const TriMesh& mesh, const std::string& path) {
  RETURN_IF_ERROR(ValidateStructure(mesh));
  const std::string text = FormatObj(mesh);
  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (file == nullptr) {
    return ErrnoStatus(errno, absl::StrCat("cannot open '", path, "' for writing"));
  }
  const bool wrote = std::fwrite(text.data(), 1, text.size(), file) == text.size();
  int err = errno;
  const bool closed = std::fclose(file) == 0;
  if (wrote && !closed) err = errno;
  if (!wrote || !closed) return ErrnoStatus(err, absl::StrCat("cannot write '", path, "'"));
  return absl::OkStatus();
}

}  // namespace tryon::mesh

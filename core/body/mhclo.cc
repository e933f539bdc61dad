#include "core/body/mhclo.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/mesh/obj_io.h"
#include "core/status_macros.h"

namespace tryon::body {

namespace {

std::vector<std::string> Fields(std::string_view line) {
  std::vector<std::string> out;
  for (absl::string_view field : absl::StrSplit(absl::string_view(line.data(), line.size()),
                                                absl::ByAnyChar(" \t\r"), absl::SkipEmpty())) {
    out.emplace_back(field.data(), field.size());
  }
  return out;
}

bool ParseInt(const std::string& text, int& out) {
  return absl::SimpleAtoi(text, &out) && out >= 0;
}

bool ParseDouble(const std::string& text, double& out) {
  return absl::SimpleAtod(text, &out) && std::isfinite(out);
}

// delete_verts names base-mesh vertices: at most as many in all as a mesh may have (MeshLimits'
// 2,000,000), so a short `0 - 2147483647` line cannot allocate gigabytes (nor overflow the loop
// variable at INT_MAX). Found by tests/fuzz/fuzz_mhclo.
constexpr int64_t kMaxDeleteVertices = 2'000'000;

}  // namespace

int MhcloBinding::max_body_vertex() const {
  int out = -1;
  for (const MhcloVertexBinding& b : vertices) {
    out = std::max({out, b.vertices[0], b.vertices[1], b.vertices[2]});
  }
  for (const MhcloScale& s : scales) out = std::max({out, s.vertex_a, s.vertex_b});
  return out;
}

absl::StatusOr<MhcloBinding> ParseMhclo(std::string_view text, std::string name) {
  MhcloBinding out;
  out.name = std::move(name);
  enum class Block { kHeader, kVerts, kDelete } block = Block::kHeader;
  int line_number = 0;
  auto error = [&](const std::string& why) {
    return absl::InvalidArgumentError(
        absl::StrCat("mhclo '", out.name, "': line ", line_number, ": ", why));
  };
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    start = end + 1;
    ++line_number;
    if (const size_t hash = line.find('#'); hash != std::string_view::npos) {
      line = line.substr(0, hash);
    }
    const std::vector<std::string> f = Fields(line);
    if (f.empty()) {
      if (end == text.size()) break;
      continue;
    }
    const bool numeric = std::isdigit(static_cast<unsigned char>(f[0][0])) != 0;
    if (!numeric) {
      block = Block::kHeader;
      const std::string& key = f[0];
      if (key == "verts") {
        block = Block::kVerts;
      } else if (key == "delete_verts") {
        block = Block::kDelete;
      } else if (key == "x_scale" || key == "y_scale" || key == "z_scale") {
        MhcloScale scale;
        if (f.size() != 4 || !ParseInt(f[1], scale.vertex_a) || !ParseInt(f[2], scale.vertex_b) ||
            !ParseDouble(f[3], scale.reference) || scale.reference <= 0) {
          return error(absl::StrCat("expected `", key, " a b s` with s > 0"));
        }
        out.scales[key[0] - 'x'] = scale;
      } else if (key == "obj_file" && f.size() >= 2) {
        out.obj_file = f[1];
      }
      if (end == text.size()) break;
      continue;
    }
    if (block == Block::kVerts) {
      MhcloVertexBinding b;
      if (f.size() == 1) {
        if (!ParseInt(f[0], b.vertices[0])) return error("bad vertex index");
        b.vertices[1] = b.vertices[2] = b.vertices[0];
      } else if (f.size() == 9) {
        for (int k = 0; k < 3; ++k) {
          if (!ParseInt(f[k], b.vertices[k])) return error(absl::StrCat("bad vertex '", f[k], "'"));
          if (!ParseDouble(f[3 + k], b.weights[k]) || !ParseDouble(f[6 + k], b.offset[k])) {
            return error("bad weight or offset");
          }
        }
      } else {
        return error(absl::StrCat("expected 1 or 9 fields, got ", f.size()));
      }
      out.vertices.push_back(b);
    } else if (block == Block::kDelete) {
      for (size_t i = 0; i < f.size(); ++i) {
        int a = 0;
        if (!ParseInt(f[i], a)) return error(absl::StrCat("bad delete_verts entry '", f[i], "'"));
        if (i + 2 < f.size() && f[i + 1] == "-") {
          int b = 0;
          if (!ParseInt(f[i + 2], b) || b < a) return error("bad delete_verts range");
          if (static_cast<int64_t>(out.delete_vertices.size()) + b - a + 1 > kMaxDeleteVertices) {
            return error(absl::StrCat("delete_verts lists over ", kMaxDeleteVertices, " vertices"));
          }
          for (int v = a; v <= b; ++v) out.delete_vertices.push_back(v);
          i += 2;
        } else {
          if (static_cast<int64_t>(out.delete_vertices.size()) + 1 > kMaxDeleteVertices) {
            return error(absl::StrCat("delete_verts lists over ", kMaxDeleteVertices, " vertices"));
          }
          out.delete_vertices.push_back(a);
        }
      }
    } else {
      return error("number outside a `verts` or `delete_verts` block");
    }
    if (end == text.size()) break;
  }
  if (out.vertices.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("mhclo '", out.name, "': no vertex bindings (`verts 0` block)"));
  }
  return out;
}

absl::StatusOr<mesh::Positions> RefitMhclo(const MhcloBinding& binding,
                                           const mesh::Positions& body) {
  const int needed = binding.max_body_vertex();
  if (needed >= body.rows()) {
    return absl::InvalidArgumentError(absl::StrCat("mhclo '", binding.name, "': uses vertex ",
                                                   needed, " but the body has ", body.rows()));
  }
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
  for (int axis = 0; axis < 3; ++axis) {
    const MhcloScale& s = binding.scales[axis];
    if (!s.present()) continue;
    scale[axis] = std::abs(body(s.vertex_a, axis) - body(s.vertex_b, axis)) / s.reference;
    if (!(scale[axis] > 0)) {
      return absl::InvalidArgumentError(absl::StrCat("mhclo '", binding.name, "': body extent ",
                                                     "between its scale vertices is zero on axis ",
                                                     axis));
    }
  }
  mesh::Positions out(binding.vertices.size(), 3);
  for (size_t g = 0; g < binding.vertices.size(); ++g) {
    const MhcloVertexBinding& b = binding.vertices[g];
    Eigen::Vector3d p = b.offset.cwiseProduct(scale);
    for (int k = 0; k < 3; ++k) p += b.weights[k] * body.row(b.vertices[k]).transpose();
    out.row(g) = p.transpose();
  }
  return out;
}

absl::StatusOr<MhcloGarment> ReadMhcloGarment(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open '", path, "'"));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  MhcloGarment out;
  ASSIGN_OR_RETURN(out.binding, ParseMhclo(buffer.str(), path));
  if (out.binding.obj_file.empty()) {
    return absl::InvalidArgumentError(absl::StrCat("mhclo '", path, "': no obj_file"));
  }
  const size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "" : path.substr(0, slash + 1);
  ASSIGN_OR_RETURN(out.mesh, mesh::ReadObj(dir + out.binding.obj_file));
  if (out.mesh.num_vertices() != static_cast<int>(out.binding.vertices.size())) {
    return absl::InvalidArgumentError(
        absl::StrCat("mhclo '", path, "': binds ", out.binding.vertices.size(), " vertices but '",
                     out.binding.obj_file, "' has ", out.mesh.num_vertices()));
  }
  return out;
}

}  // namespace tryon::body

#include "core/body/morph_target.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <system_error>
#include <utility>

#include "absl/strings/str_cat.h"

namespace tryon::body {

namespace {

// Debian's abseil has its own string_view type, so the tokenising here is plain std.
constexpr std::string_view kWhitespace = " \t\r\v\f";

std::vector<std::string_view> SplitWhitespace(std::string_view line) {
  std::vector<std::string_view> tokens;
  size_t pos = line.find_first_not_of(kWhitespace);
  while (pos != std::string_view::npos) {
    const size_t end = line.find_first_of(kWhitespace, pos);
    tokens.push_back(line.substr(pos, end == std::string_view::npos ? end : end - pos));
    pos = end == std::string_view::npos ? end : line.find_first_not_of(kWhitespace, end);
  }
  return tokens;
}

template <typename T>
bool ParseNumber(std::string_view token, T& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  const char* end = token.data() + token.size();
  const auto [ptr, error] = std::from_chars(token.data(), end, value);
  return error == std::errc() && ptr == end;
}

}  // namespace

absl::StatusOr<MorphTarget> ParseMorphTarget(std::string_view text, std::string name,
                                             int num_vertices) {
  MorphTarget target;
  target.name = std::move(name);
  int line_number = 0;
  size_t line_start = 0;
  while (line_start < text.size()) {
    size_t line_end = text.find('\n', line_start);
    if (line_end == std::string_view::npos) line_end = text.size();
    std::string_view line = text.substr(line_start, line_end - line_start);
    line_start = line_end + 1;
    ++line_number;
    const size_t hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    const std::vector<std::string_view> tokens = SplitWhitespace(line);
    if (tokens.empty()) continue;
    auto malformed = [&](const std::string& why) {
      return absl::InvalidArgumentError(
          absl::StrCat("morph target '", target.name, "' line ", line_number, ": ", why));
    };
    if (tokens.size() != 4) {
      return malformed(absl::StrCat("expected `vertex dx dy dz`, got ", tokens.size(), " fields"));
    }
    MorphOffset entry;
    if (!ParseNumber(tokens[0], entry.vertex)) {
      return malformed(absl::StrCat("bad vertex index '", std::string(tokens[0]), "'"));
    }
    if (entry.vertex < 0 || (num_vertices >= 0 && entry.vertex >= num_vertices)) {
      return malformed(absl::StrCat("vertex index ", entry.vertex, " out of range [0, ",
                                    num_vertices >= 0 ? absl::StrCat(num_vertices) : "inf", ")"));
    }
    for (int k = 0; k < 3; ++k) {
      double value = 0.0;
      if (!ParseNumber(tokens[k + 1], value) || !std::isfinite(value)) {
        return malformed(absl::StrCat("bad offset component '", std::string(tokens[k + 1]), "'"));
      }
      entry.offset[k] = value;
    }
    target.offsets.push_back(entry);
  }
  return target;
}

absl::StatusOr<MorphTarget> ReadMorphTarget(const std::string& path, int num_vertices) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open morph target '", path, "'"));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return absl::DataLossError(absl::StrCat("error reading morph target '", path, "'"));
  return ParseMorphTarget(buffer.str(), path, num_vertices);
}

absl::Status ApplyMorphTarget(const MorphTarget& target, double weight,
                              mesh::Positions& positions) {
  if (!std::isfinite(weight)) {
    return absl::InvalidArgumentError(
        absl::StrCat("morph target '", target.name, "': weight is not finite"));
  }
  const int num_vertices = static_cast<int>(positions.rows());
  for (const MorphOffset& entry : target.offsets) {
    if (entry.vertex < 0 || entry.vertex >= num_vertices) {
      return absl::InvalidArgumentError(absl::StrCat("morph target '", target.name, "': vertex ",
                                                     entry.vertex, " out of range for a mesh of ",
                                                     num_vertices, " vertices"));
    }
  }
  for (const MorphOffset& entry : target.offsets) {
    positions.row(entry.vertex) += weight * entry.offset.transpose();
  }
  return absl::OkStatus();
}

absl::StatusOr<mesh::Positions> MorphTargetOffsets(const MorphTarget& target, int num_vertices,
                                                   double weight) {
  mesh::Positions offsets = mesh::Positions::Zero(std::max(num_vertices, 0), 3);
  absl::Status status = ApplyMorphTarget(target, weight, offsets);
  if (!status.ok()) return status;
  return offsets;
}

}  // namespace tryon::body

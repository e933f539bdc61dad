#include "core/correspondence/marker_file.h"

#include <charconv>

#include "absl/strings/str_cat.h"

namespace tryon::correspondence {
namespace {

bool ParseIndex(std::string_view token, int* value) {
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, *value);
  return ec == std::errc() && ptr == end && *value >= 0;
}

// Tokens separated by blanks, tabs, commas or carriage returns.
std::vector<std::string_view> Tokens(std::string_view line) {
  std::vector<std::string_view> tokens;
  constexpr std::string_view kSeparators = " \t\r,";
  size_t pos = 0;
  while ((pos = line.find_first_not_of(kSeparators, pos)) != std::string_view::npos) {
    const size_t end = std::min(line.find_first_of(kSeparators, pos), line.size());
    tokens.push_back(line.substr(pos, end - pos));
    pos = end;
  }
  return tokens;
}

}  // namespace

absl::StatusOr<std::vector<Marker>> ParseMarkerFile(std::string_view text,
                                                    const std::string& file_name) {
  std::vector<Marker> markers;
  int line_number = 0;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    start = end + 1;
    ++line_number;
    line = line.substr(0, line.find('#'));
    const std::vector<std::string_view> tokens = Tokens(line);
    if (tokens.empty()) continue;
    Marker m;
    if (tokens.size() != 2 || !ParseIndex(tokens[0], &m.source) ||
        !ParseIndex(tokens[1], &m.target)) {
      std::string shown;
      for (std::string_view t : tokens)
        absl::StrAppend(&shown, shown.empty() ? "" : " ", std::string(t));
      return absl::InvalidArgumentError(
          absl::StrCat(file_name, ":", line_number,
                       ": expected 'source_index target_index' (two 0-based vertex indices), got '",
                       shown, "'"));
    }
    markers.push_back(m);
  }
  if (markers.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(file_name, ": no marker pairs (one 'source_index target_index' per line)"));
  }
  return markers;
}

}  // namespace tryon::correspondence

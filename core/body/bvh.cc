#include "core/body/bvh.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <system_error>
#include <utility>

#include <Eigen/SVD>

#include "absl/strings/str_cat.h"

namespace tryon::body {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr std::string_view kBlank = " \t\r\v\f";

using Transforms = std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>>;

struct Token {
  std::string_view text;
  int line = 0;
};

std::vector<std::string_view> SplitBlank(std::string_view line) {
  std::vector<std::string_view> tokens;
  size_t pos = line.find_first_not_of(kBlank);
  while (pos != std::string_view::npos) {
    const size_t end = line.find_first_of(kBlank, pos);
    tokens.push_back(line.substr(pos, end == std::string_view::npos ? end : end - pos));
    pos = end == std::string_view::npos ? end : line.find_first_not_of(kBlank, end);
  }
  return tokens;
}

bool EqualsIgnoreCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    const char x = static_cast<char>(std::tolower(static_cast<unsigned char>(a[i])));
    const char y = static_cast<char>(std::tolower(static_cast<unsigned char>(b[i])));
    if (x != y) return false;
  }
  return true;
}

bool ParseDouble(std::string_view token, double& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  const char* end = token.data() + token.size();
  const auto [ptr, error] = std::from_chars(token.data(), end, value);
  return error == std::errc() && ptr == end && std::isfinite(value);
}

bool ParseInt(std::string_view token, int64_t& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  const char* end = token.data() + token.size();
  const auto [ptr, error] = std::from_chars(token.data(), end, value);
  return error == std::errc() && ptr == end;
}

bool ParseChannel(std::string_view text, BvhChannel& channel) {
  static constexpr std::array<std::pair<std::string_view, BvhChannel>, 6> kNames = {{
      {"Xposition", BvhChannel::kXposition},
      {"Yposition", BvhChannel::kYposition},
      {"Zposition", BvhChannel::kZposition},
      {"Xrotation", BvhChannel::kXrotation},
      {"Yrotation", BvhChannel::kYrotation},
      {"Zrotation", BvhChannel::kZrotation},
  }};
  for (const auto& [name, value] : kNames) {
    if (EqualsIgnoreCase(text, name)) {
      channel = value;
      return true;
    }
  }
  return false;
}

// "Frames: 14", "Frames:14", "Frame Time: 0.04": the value after `keyword` and a colon, or empty
// when the line does not start with the keyword.
std::optional<std::string_view> ValueAfter(std::string_view line, std::string_view keyword) {
  const size_t start = line.find_first_not_of(kBlank);
  if (start == std::string_view::npos) return std::nullopt;
  line.remove_prefix(start);
  // Collapse the keyword's single blanks ("Frame Time") against any run of blanks in the line.
  size_t i = 0;
  for (size_t k = 0; k < keyword.size(); ++k) {
    if (keyword[k] == ' ') {
      if (i >= line.size() || kBlank.find(line[i]) == std::string_view::npos) return std::nullopt;
      while (i < line.size() && kBlank.find(line[i]) != std::string_view::npos) ++i;
      continue;
    }
    if (i >= line.size() || std::tolower(static_cast<unsigned char>(line[i])) !=
                                std::tolower(static_cast<unsigned char>(keyword[k]))) {
      return std::nullopt;
    }
    ++i;
  }
  while (i < line.size() && kBlank.find(line[i]) != std::string_view::npos) ++i;
  if (i >= line.size() || line[i] != ':') return std::nullopt;
  ++i;
  std::string_view rest = line.substr(i);
  const size_t first = rest.find_first_not_of(kBlank);
  if (first == std::string_view::npos) return std::string_view();
  rest.remove_prefix(first);
  const size_t last = rest.find_last_not_of(kBlank);
  return rest.substr(0, last + 1);
}

class BvhParser {
 public:
  explicit BvhParser(std::string name) { bvh_.name = std::move(name); }

  absl::StatusOr<Bvh> Parse(std::string_view text) {
    // Split into lines; hierarchy tokens until the MOTION line.
    std::vector<std::pair<std::string_view, int>> lines;
    size_t start = 0;
    int number = 0;
    while (start <= text.size()) {
      size_t end = text.find('\n', start);
      if (end == std::string_view::npos) end = text.size();
      lines.emplace_back(text.substr(start, end - start), ++number);
      if (end == text.size()) break;
      start = end + 1;
    }
    std::vector<Token> tokens;
    size_t motion_line = lines.size();
    for (size_t l = 0; l < lines.size(); ++l) {
      const std::vector<std::string_view> parts = SplitBlank(lines[l].first);
      if (!parts.empty() && EqualsIgnoreCase(parts[0], "MOTION")) {
        if (parts.size() > 1) return Error(lines[l].second, "unexpected text after MOTION");
        motion_line = l;
        break;
      }
      for (std::string_view part : parts) tokens.push_back({part, lines[l].second});
    }
    // Where the hierarchy ends: the MOTION line, else the last line.
    const int hierarchy_end =
        motion_line < lines.size() ? lines[motion_line].second : lines.back().second;
    absl::Status status = ParseHierarchy(tokens, hierarchy_end);
    if (!status.ok()) return status;
    if (motion_line == lines.size()) {
      return Error(lines.back().second, "no MOTION section");
    }
    status = ParseMotion(lines, motion_line + 1);
    if (!status.ok()) return status;
    return std::move(bvh_);
  }

 private:
  absl::Status Error(int line, const std::string& why) const {
    return absl::InvalidArgumentError(
        absl::StrCat("bvh '", bvh_.name, "': line ", line, ": ", why));
  }

  struct Block {
    int joint = -1;
    bool end_site = false;
    bool has_offset = false;
    bool has_channels = false;
    int line = 0;
  };

  absl::Status ParseHierarchy(const std::vector<Token>& tokens, int last_line) {
    if (tokens.empty() || !EqualsIgnoreCase(tokens[0].text, "HIERARCHY")) {
      return Error(tokens.empty() ? last_line : tokens[0].line, "expected HIERARCHY");
    }
    std::vector<Block> stack;
    const size_t n = tokens.size();
    size_t pos = 1;
    auto expect_open = [&](size_t at, int line, const std::string& what) -> absl::Status {
      if (at >= n || tokens[at].text != "{") {
        return Error(at < n ? tokens[at].line : line, absl::StrCat("expected '{' after ", what));
      }
      return absl::OkStatus();
    };
    while (pos < n) {
      const Token& token = tokens[pos];
      const bool is_root = EqualsIgnoreCase(token.text, "ROOT");
      if (is_root || EqualsIgnoreCase(token.text, "JOINT")) {
        if (is_root && !stack.empty()) return Error(token.line, "ROOT inside another block");
        if (!is_root && (stack.empty() || stack.back().end_site)) {
          return Error(token.line, "JOINT outside a ROOT or JOINT block");
        }
        size_t end = pos + 1;
        while (end < n && tokens[end].line == token.line) ++end;
        size_t name_end = end;
        if (name_end > pos + 1 && tokens[name_end - 1].text == "{") --name_end;
        if (name_end == pos + 1) {
          return Error(token.line, absl::StrCat(std::string(token.text), " without a name"));
        }
        // The name is the rest of the line, blanks inside kept as written.
        const char* first = tokens[pos + 1].text.data();
        const char* last = tokens[name_end - 1].text.data() + tokens[name_end - 1].text.size();
        BvhJoint joint;
        joint.name = std::string(first, last - first);
        joint.parent = stack.empty() ? -1 : stack.back().joint;
        joint.line = token.line;
        if (bvh_.joints.size() >= 100000) return Error(token.line, "too many joints");
        absl::Status status = expect_open(name_end, token.line, absl::StrCat("'", joint.name, "'"));
        if (!status.ok()) return status;
        stack.push_back({static_cast<int>(bvh_.joints.size()), false, false, false, token.line});
        bvh_.joints.push_back(std::move(joint));
        pos = name_end + 1;
      } else if (EqualsIgnoreCase(token.text, "End")) {
        if (pos + 1 >= n || !EqualsIgnoreCase(tokens[pos + 1].text, "Site") ||
            tokens[pos + 1].line != token.line) {
          return Error(token.line, "expected 'End Site'");
        }
        if (stack.empty() || stack.back().end_site) {
          return Error(token.line, "End Site outside a joint");
        }
        BvhJoint& parent = bvh_.joints[stack.back().joint];
        if (parent.has_end_site) {
          return Error(token.line, absl::StrCat("joint '", parent.name, "' has a second End Site"));
        }
        parent.has_end_site = true;
        absl::Status status = expect_open(pos + 2, token.line, "End Site");
        if (!status.ok()) return status;
        stack.push_back({stack.back().joint, true, false, false, token.line});
        pos += 3;
      } else if (EqualsIgnoreCase(token.text, "OFFSET")) {
        if (stack.empty()) return Error(token.line, "OFFSET outside a block");
        Block& block = stack.back();
        if (block.has_offset) return Error(token.line, "second OFFSET in one block");
        Eigen::Vector3d offset;
        for (int k = 0; k < 3; ++k) {
          const size_t at = pos + 1 + k;
          if (at >= n || tokens[at].line != token.line) {
            return Error(token.line, "OFFSET needs three numbers");
          }
          if (!ParseDouble(tokens[at].text, offset[k])) {
            return Error(token.line,
                         absl::StrCat("bad OFFSET number '", std::string(tokens[at].text), "'"));
          }
        }
        if (pos + 4 < n && tokens[pos + 4].line == token.line && tokens[pos + 4].text != "}") {
          return Error(token.line, "OFFSET needs exactly three numbers");
        }
        BvhJoint& joint = bvh_.joints[block.joint];
        (block.end_site ? joint.end_site : joint.offset) = offset;
        block.has_offset = true;
        pos += 4;
      } else if (EqualsIgnoreCase(token.text, "CHANNELS")) {
        if (stack.empty() || stack.back().end_site) {
          return Error(token.line, "CHANNELS outside a joint");
        }
        Block& block = stack.back();
        if (block.has_channels) return Error(token.line, "second CHANNELS in one joint");
        int64_t count = 0;
        if (pos + 1 >= n || tokens[pos + 1].line != token.line ||
            !ParseInt(tokens[pos + 1].text, count) || count < 0 || count > 6) {
          return Error(token.line, "CHANNELS needs a count from 0 to 6");
        }
        BvhJoint& joint = bvh_.joints[block.joint];
        for (int64_t c = 0; c < count; ++c) {
          const size_t at = pos + 2 + c;
          BvhChannel channel;
          if (at >= n || tokens[at].line != token.line) {
            return Error(token.line, absl::StrCat("CHANNELS ", count, " lists ", c, " channels"));
          }
          if (!ParseChannel(tokens[at].text, channel)) {
            return Error(token.line,
                         absl::StrCat("unknown channel '", std::string(tokens[at].text), "'"));
          }
          if (std::find(joint.channels.begin(), joint.channels.end(), channel) !=
              joint.channels.end()) {
            return Error(token.line,
                         absl::StrCat("channel '", std::string(tokens[at].text), "' repeated"));
          }
          joint.channels.push_back(channel);
        }
        const size_t after = pos + 2 + count;
        if (after < n && tokens[after].line == token.line && tokens[after].text != "}") {
          return Error(token.line, absl::StrCat("CHANNELS ", count, " lists more channels"));
        }
        joint.first_channel = bvh_.num_channels;
        bvh_.num_channels += static_cast<int>(count);
        block.has_channels = true;
        pos = after;
      } else if (token.text == "}") {
        if (stack.empty()) return Error(token.line, "unmatched '}'");
        const Block& block = stack.back();
        if (!block.has_offset) {
          const BvhJoint& joint = bvh_.joints[block.joint];
          return Error(token.line,
                       block.end_site ? absl::StrCat("End Site of '", joint.name, "' has no OFFSET")
                                      : absl::StrCat("joint '", joint.name, "' has no OFFSET"));
        }
        stack.pop_back();
        ++pos;
      } else {
        return Error(token.line, absl::StrCat("unexpected '", std::string(token.text), "'"));
      }
    }
    if (!stack.empty()) {
      return Error(last_line, absl::StrCat("missing '}': the hierarchy ends inside '",
                                           bvh_.joints[stack.back().joint].name, "'"));
    }
    if (bvh_.joints.empty()) return Error(last_line, "no ROOT");
    return absl::OkStatus();
  }

  absl::Status ParseMotion(const std::vector<std::pair<std::string_view, int>>& lines,
                           size_t first) {
    size_t l = first;
    auto next_nonblank = [&]() {
      while (l < lines.size() &&
             lines[l].first.find_first_not_of(kBlank) == std::string_view::npos) {
        ++l;
      }
    };
    next_nonblank();
    const int end_line = lines.back().second;
    if (l >= lines.size()) return Error(end_line, "expected 'Frames: N'");
    const auto frames_text = ValueAfter(lines[l].first, "Frames");
    int64_t frames = 0;
    if (!frames_text || !ParseInt(*frames_text, frames) || frames < 0 || frames > 100000000) {
      return Error(lines[l].second, "expected 'Frames: N' with N >= 0");
    }
    ++l;
    next_nonblank();
    if (l >= lines.size()) return Error(end_line, "expected 'Frame Time: t'");
    const auto time_text = ValueAfter(lines[l].first, "Frame Time");
    if (!time_text || !ParseDouble(*time_text, bvh_.frame_time) || bvh_.frame_time < 0.0) {
      return Error(lines[l].second, "expected 'Frame Time: t' with t >= 0");
    }
    ++l;
    const int channels = bvh_.num_channels;
    std::vector<double> values;
    int64_t rows = 0;
    for (; l < lines.size(); ++l) {
      const std::vector<std::string_view> parts = SplitBlank(lines[l].first);
      if (parts.empty()) continue;
      if (rows == frames) {
        return Error(lines[l].second, absl::StrCat("more than the ", frames, " frames announced"));
      }
      if (static_cast<int64_t>(parts.size()) != channels) {
        return Error(lines[l].second, absl::StrCat("frame ", rows, ": expected ", channels,
                                                   " values, got ", parts.size()));
      }
      for (std::string_view part : parts) {
        double value = 0.0;
        if (!ParseDouble(part, value)) {
          return Error(lines[l].second,
                       absl::StrCat("frame ", rows, ": bad number '", std::string(part), "'"));
        }
        values.push_back(value);
      }
      ++rows;
    }
    if (rows != frames && channels > 0) {
      return Error(end_line, absl::StrCat("the file ends after ", rows, " of ", frames, " frames"));
    }
    bvh_.motion.resize(frames, channels);
    if (channels > 0) {
      std::copy(values.begin(), values.end(), bvh_.motion.data());
    }
    return absl::OkStatus();
  }

  Bvh bvh_;
};

Eigen::Isometry3d LocalTransform(const Bvh& bvh, int j, int frame) {
  const BvhJoint& joint = bvh.joints[j];
  Eigen::Vector3d translation = joint.offset;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  if (frame >= 0) {
    const double* row = bvh.motion.row(frame).data() + joint.first_channel;
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      const double value = row[c];
      switch (joint.channels[c]) {
        case BvhChannel::kXposition:
          translation.x() += value;
          break;
        case BvhChannel::kYposition:
          translation.y() += value;
          break;
        case BvhChannel::kZposition:
          translation.z() += value;
          break;
        case BvhChannel::kXrotation:
          rotation = rotation * Eigen::AngleAxisd(value * kPi / 180.0, Eigen::Vector3d::UnitX());
          break;
        case BvhChannel::kYrotation:
          rotation = rotation * Eigen::AngleAxisd(value * kPi / 180.0, Eigen::Vector3d::UnitY());
          break;
        case BvhChannel::kZrotation:
          rotation = rotation * Eigen::AngleAxisd(value * kPi / 180.0, Eigen::Vector3d::UnitZ());
          break;
      }
    }
  }
  Eigen::Isometry3d local = Eigen::Isometry3d::Identity();
  local.linear() = rotation;
  local.translation() = translation;
  return local;
}

Transforms GlobalTransforms(const Bvh& bvh, int frame) {
  Transforms global(bvh.joints.size());
  for (size_t j = 0; j < bvh.joints.size(); ++j) {
    const Eigen::Isometry3d local = LocalTransform(bvh, static_cast<int>(j), frame);
    const int parent = bvh.joints[j].parent;
    global[j] = parent < 0 ? local : global[parent] * local;
  }
  return global;
}

// The smallest rotation taking direction a onto direction b.
Eigen::Matrix3d MinimalRotation(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return Eigen::Quaterniond::FromTwoVectors(a, b).toRotationMatrix();
}

// The 24 rotations that permute the axes with signs.
std::vector<Eigen::Matrix3d> AxisRotations() {
  std::vector<Eigen::Matrix3d> out;
  const std::array<std::array<int, 3>, 6> perms = {
      {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
  for (const auto& p : perms) {
    for (int signs = 0; signs < 8; ++signs) {
      Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
      for (int r = 0; r < 3; ++r) m(r, p[r]) = (signs >> r) & 1 ? -1.0 : 1.0;
      if (m.determinant() > 0.0) out.push_back(m);
    }
  }
  return out;
}

struct BoneMappingEntry {
  std::vector<std::string> bones;
  bool align = true;
};

BvhBoneMapping Entry(std::string joint, std::vector<std::string> bones, bool align = true) {
  return BvhBoneMapping{std::move(joint), std::move(bones), align};
}

}  // namespace

int Bvh::FindJoint(std::string_view name) const {
  for (size_t j = 0; j < joints.size(); ++j) {
    if (joints[j].name == name) return static_cast<int>(j);
  }
  return -1;
}

absl::StatusOr<Bvh> ParseBvh(std::string_view text, std::string name) {
  BvhParser parser(std::move(name));
  return parser.Parse(text);
}

absl::StatusOr<Bvh> ReadBvh(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open bvh '", path, "'"));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return absl::DataLossError(absl::StrCat("error reading bvh '", path, "'"));
  return ParseBvh(buffer.str(), path);
}

absl::StatusOr<Transforms> BvhGlobalTransforms(const Bvh& bvh, int frame) {
  if (frame != kBvhRestFrame && (frame < 0 || frame >= bvh.num_frames())) {
    return absl::InvalidArgumentError(absl::StrCat("bvh '", bvh.name, "': frame ", frame,
                                                   " out of range [0, ", bvh.num_frames(), ")"));
  }
  return GlobalTransforms(bvh, frame);
}

std::string NormalizeBoneName(std::string_view name) {
  std::string out;
  out.reserve(name.size());
  bool leading = true;
  for (char c : name) {
    const bool separator = c == '_' || c == '.' || c == '-' || c == ' ' || c == '\t';
    if (separator && !leading) continue;
    leading = leading && separator;
    out.push_back(separator ? c : static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  }
  return out;
}

const std::vector<BvhBoneMapping>& MakeHumanGameRigMapping() {
  static const std::vector<BvhBoneMapping>* table = [] {
    auto* t = new std::vector<BvhBoneMapping>{
        Entry("Root", {"root"}),      Entry("Hips", {"pelvis.L", "pelvis.R"}, /*align=*/false),
        Entry("Spine1", {"spine03"}), Entry("Spine2", {"spine02"}),
        Entry("Spine3", {"spine01"}), Entry("Neck", {"neck01"}),
        Entry("Head", {"head"}),      Entry("Jaw", {"jaw"}, /*align=*/false),
    };
    for (const char* side : {"L", "R"}) {
      const std::string s = side;
      auto add = [&](const std::string& joint, std::vector<std::string> bones, bool align = true) {
        for (std::string& bone : bones) bone += "." + s;
        t->push_back(Entry(joint + "_" + s, std::move(bones), align));
      };
      add("Eye", {"eye"}, /*align=*/false);
      add("Clavicle", {"clavicle"});
      add("UpArm", {"upperarm01"});
      add("LoArm", {"lowerarm01"});
      add("Hand", {"wrist"});
      const std::array<const char*, 5> fingers = {"Thumb", "Index", "Middle", "Ring", "Pinky"};
      for (int f = 0; f < 5; ++f) {
        for (int k = 1; k <= 3; ++k) {
          add(absl::StrCat(fingers[f], k), {absl::StrCat("finger", f + 1, "-", k)});
        }
      }
      add("UpLeg", {"upperleg01"});
      add("LoLeg", {"lowerleg01"});
      add("Foot", {"foot"});
      add("Toe", {"toe1-1", "toe2-1", "toe3-1", "toe4-1", "toe5-1"});
    }
    return t;
  }();
  return *table;
}

absl::StatusOr<BvhRetargeter> BvhRetargeter::Create(const Bvh& bvh, const Skeleton& skeleton,
                                                    const BvhRetargetOptions& options) {
  const int num_bones = skeleton.num_bones();
  const int num_joints = static_cast<int>(bvh.joints.size());
  if (num_bones == 0)
    return absl::InvalidArgumentError("bvh retargeting: the skeleton has no bones");
  BvhRetargeter r;
  r.bvh_ = bvh;
  r.skeleton_ = skeleton;
  r.root_translation_ = options.root_translation;
  r.joint_of_bone_.assign(num_bones, -1);

  // Table lookups by normalised name; options first.
  std::map<std::string, BoneMappingEntry> table;
  for (const auto* list : {&options.mapping, &MakeHumanGameRigMapping()}) {
    for (const BvhBoneMapping& entry : *list) {
      table.emplace(NormalizeBoneName(entry.bvh_joint), BoneMappingEntry{entry.bones, entry.align});
    }
  }
  std::map<std::string, std::vector<int>> bones_by_normalized;
  for (int b = 0; b < num_bones; ++b) {
    bones_by_normalized[NormalizeBoneName(skeleton.bone(b).name)].push_back(b);
  }
  std::vector<bool> joint_aligns(num_joints, true);
  std::vector<bool> joint_matched(num_joints, false);
  for (int j = 0; j < num_joints; ++j) {
    const std::string& name = bvh.joints[j].name;
    std::vector<int> bones;
    bool align = true;
    if (const int b = skeleton.FindBone(name); b >= 0) {
      bones.push_back(b);
    } else if (const auto it = table.find(NormalizeBoneName(name)); it != table.end()) {
      for (const std::string& bone_name : it->second.bones) {
        if (const int b = skeleton.FindBone(bone_name); b >= 0) bones.push_back(b);
      }
      align = it->second.align;
    } else if (const auto it = bones_by_normalized.find(NormalizeBoneName(name));
               it != bones_by_normalized.end() && it->second.size() == 1) {
      bones.push_back(it->second[0]);
    }
    bool any = false;
    for (int b : bones) {
      if (r.joint_of_bone_[b] >= 0) continue;  // an earlier joint drives it
      r.joint_of_bone_[b] = j;
      r.matches_.push_back({j, b, false});
      any = true;
    }
    joint_aligns[j] = align;
    joint_matched[j] = any;
    if (any) {
      ++r.num_matched_joints_;
    } else {
      r.ignored_.push_back(name);
    }
  }
  if (r.num_matched_joints_ == 0) {
    return absl::InvalidArgumentError(absl::StrCat("bvh '", bvh.name, "': none of its ", num_joints,
                                                   " joints matches a skeleton bone"));
  }

  // Rest positions of the BVH joints.
  const Transforms rest = GlobalTransforms(bvh, kBvhRestFrame);
  std::vector<std::vector<int>> bvh_children(num_joints);
  for (int j = 0; j < num_joints; ++j) {
    if (bvh.joints[j].parent >= 0) bvh_children[bvh.joints[j].parent].push_back(j);
  }

  // Segment pairs per driven bone: (skeleton segment, BVH rest segment).
  struct Segment {
    Eigen::Vector3d skeleton;
    Eigen::Vector3d bvh;
  };
  std::vector<std::vector<Segment>> segments(num_bones);
  for (int b = 0; b < num_bones; ++b) {
    const int j = r.joint_of_bone_[b];
    if (j < 0 || !joint_aligns[j]) continue;
    const Eigen::Vector3d head = skeleton.bone(b).head;
    const Eigen::Vector3d joint_position = rest[j].translation();
    // Nearest aligned, matched BVH descendants of j (stop descending at matched joints).
    std::vector<int> stack = bvh_children[j];
    while (!stack.empty()) {
      const int k = stack.back();
      stack.pop_back();
      if (!joint_matched[k]) {
        stack.insert(stack.end(), bvh_children[k].begin(), bvh_children[k].end());
        continue;
      }
      if (!joint_aligns[k]) continue;
      for (int c = 0; c < num_bones; ++c) {
        if (r.joint_of_bone_[c] != k || c == b || !skeleton.IsDescendant(c, b)) continue;
        segments[b].push_back(
            {skeleton.bone(c).head - head, rest[k].translation() - joint_position});
      }
    }
    if (segments[b].empty() && bvh.joints[j].has_end_site) {
      segments[b].push_back(
          {skeleton.bone(b).tail - head, rest[j].linear() * bvh.joints[j].end_site});
    }
    // Drop degenerate segments.
    std::erase_if(segments[b], [](const Segment& s) {
      return !(s.skeleton.norm() > 1e-9) || !(s.bvh.norm() > 1e-12);
    });
  }

  // Axes and scale.
  double skeleton_length = 0.0, bvh_length = 0.0;
  for (const auto& list : segments) {
    for (const Segment& s : list) {
      skeleton_length += s.skeleton.norm();
      bvh_length += s.bvh.norm();
    }
  }
  r.scale_ = bvh_length > 0.0 ? skeleton_length / bvh_length : 1.0;
  if (options.axes) {
    r.axes_ = *options.axes;
  } else {
    double best = -std::numeric_limits<double>::infinity();
    for (const Eigen::Matrix3d& candidate : AxisRotations()) {
      double score = 0.0;
      for (const auto& list : segments) {
        for (const Segment& s : list) {
          score += s.skeleton.dot(candidate * s.bvh.normalized());
        }
      }
      if (score > best + 1e-12) {
        best = score;
        r.axes_ = candidate;
      }
    }
  }

  // Alignments, top-down (bones are in topological order).
  r.alignment_.assign(num_bones, Eigen::Matrix3d::Identity());
  std::vector<int> driven_ancestor(num_bones, -1);
  for (int b = 0; b < num_bones; ++b) {
    const int parent = skeleton.bone(b).parent;
    if (parent >= 0)
      driven_ancestor[b] = r.joint_of_bone_[parent] >= 0 ? parent : driven_ancestor[parent];
    const Eigen::Matrix3d inherited =
        driven_ancestor[b] >= 0 ? r.alignment_[driven_ancestor[b]] : Eigen::Matrix3d::Identity();
    r.alignment_[b] = inherited;
    if (r.joint_of_bone_[b] < 0 || segments[b].empty()) continue;
    // Wahba: maximise sum w (t . W s) over rotations W, s = inherited * skeleton segment (unit),
    // t = C * BVH segment (unit), w = skeleton length.
    Eigen::Matrix3d B = Eigen::Matrix3d::Zero();
    Eigen::Vector3d s_sum = Eigen::Vector3d::Zero(), t_sum = Eigen::Vector3d::Zero();
    for (const Segment& seg : segments[b]) {
      const double w = seg.skeleton.norm();
      const Eigen::Vector3d s = inherited * seg.skeleton.normalized();
      const Eigen::Vector3d t = r.axes_ * seg.bvh.normalized();
      B += w * t * s.transpose();
      s_sum += w * s;
      t_sum += w * t;
    }
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(B, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Vector3d sigma = svd.singularValues();
    Eigen::Matrix3d W;
    if (sigma(1) > 1e-6 * sigma(0)) {
      Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
      d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
      W = svd.matrixU() * d * svd.matrixV().transpose();
    } else {
      W = MinimalRotation(s_sum, t_sum);
    }
    r.alignment_[b] = W * inherited;
  }
  for (Match& match : r.matches_) {
    match.aligned = !segments[match.bone].empty();
  }
  return r;
}

absl::StatusOr<Pose> BvhRetargeter::PoseAt(int frame) const {
  if (frame != kBvhRestFrame && (frame < 0 || frame >= bvh_.num_frames())) {
    return absl::InvalidArgumentError(absl::StrCat("bvh '", bvh_.name, "': frame ", frame,
                                                   " out of range [0, ", bvh_.num_frames(), ")"));
  }
  const Transforms global = GlobalTransforms(bvh_, frame);
  const int num_bones = skeleton_.num_bones();
  std::vector<Eigen::Matrix3d> world(num_bones);
  Pose pose;
  pose.rotations.resize(num_bones);
  for (int b = 0; b < num_bones; ++b) {
    const int parent = skeleton_.bone(b).parent;
    const Eigen::Matrix3d parent_world = parent >= 0 ? world[parent] : Eigen::Matrix3d::Identity();
    const int j = joint_of_bone_[b];
    if (j < 0) {
      world[b] = parent_world;
      pose.rotations[b] = Eigen::Quaterniond::Identity();
      continue;
    }
    world[b] = axes_ * global[j].linear() * axes_.transpose() * alignment_[b];
    pose.rotations[b] = Eigen::Quaterniond(parent_world.transpose() * world[b]).normalized();
  }
  if (root_translation_ && frame >= 0) {
    // The displacement of the (first) BVH root from its rest position.
    const Eigen::Vector3d displacement = global[0].translation() - bvh_.joints[0].offset;
    pose.root_translation = scale_ * (axes_ * displacement);
  }
  return pose;
}

absl::StatusOr<BvhPoseResult> PoseFromBvhFrame(const Bvh& bvh, int frame, const Skeleton& skeleton,
                                               const BvhRetargetOptions& options) {
  absl::StatusOr<BvhRetargeter> retargeter = BvhRetargeter::Create(bvh, skeleton, options);
  if (!retargeter.ok()) return retargeter.status();
  absl::StatusOr<Pose> pose = retargeter->PoseAt(frame);
  if (!pose.ok()) return pose.status();
  BvhPoseResult result;
  result.pose = *std::move(pose);
  result.matched_joints = retargeter->num_matched_joints();
  result.ignored = retargeter->ignored_joints();
  result.ignored_joints = static_cast<int>(result.ignored.size());
  result.scale = retargeter->scale();
  result.axes = retargeter->axes();
  return result;
}

}  // namespace tryon::body

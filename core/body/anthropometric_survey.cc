#include "core/body/anthropometric_survey.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <system_error>
#include <utility>

#include "absl/strings/str_cat.h"

namespace tryon::body {

namespace {

// Debian's abseil has its own string_view type: the text handling here is plain std.

std::string ToLower(std::string_view text) {
  std::string out(text);
  for (char& c : out) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return out;
}

std::string_view Trim(std::string_view text) {
  constexpr std::string_view kSpace = " \t\r\v\f";
  const size_t begin = text.find_first_not_of(kSpace);
  if (begin == std::string_view::npos) return {};
  const size_t end = text.find_last_not_of(kSpace);
  return text.substr(begin, end - begin + 1);
}

bool ParseDouble(std::string_view token, double& value) {
  token = Trim(token);
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty()) return false;
  const char* end = token.data() + token.size();
  const auto [ptr, error] = std::from_chars(token.data(), end, value);
  return error == std::errc() && ptr == end && std::isfinite(value);
}

struct CsvRecord {
  int line = 0;  // 1-based line on which the record starts
  std::vector<std::string> fields;
};

// Splits RFC 4180 text into records. Blank lines (no characters other than the line end) are
// skipped.
absl::StatusOr<std::vector<CsvRecord>> SplitCsv(std::string_view text,
                                                const std::string& source_name) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  std::vector<CsvRecord> records;
  int line = 1;
  size_t i = 0;
  const size_t n = text.size();
  while (i < n) {
    // Skip blank lines.
    if (text[i] == '\n') {
      ++line;
      ++i;
      continue;
    }
    if (text[i] == '\r' && (i + 1 == n || text[i + 1] == '\n')) {
      ++i;
      continue;
    }
    CsvRecord record;
    record.line = line;
    std::string field;
    bool end_of_record = false;
    while (!end_of_record) {
      field.clear();
      if (i < n && text[i] == '"') {
        const int quote_line = line;
        ++i;
        bool closed = false;
        while (i < n) {
          const char c = text[i];
          if (c == '"') {
            if (i + 1 < n && text[i + 1] == '"') {
              field.push_back('"');
              i += 2;
              continue;
            }
            ++i;
            closed = true;
            break;
          }
          if (c == '\n') ++line;
          field.push_back(c);
          ++i;
        }
        if (!closed) {
          return absl::InvalidArgumentError(absl::StrCat(
              "survey file '", source_name, "' line ", quote_line, ": unterminated quoted field"));
        }
        // Anything between the closing quote and the separator (other than spaces) is malformed.
        while (i < n && text[i] != ',' && text[i] != '\n' && text[i] != '\r') {
          if (text[i] != ' ' && text[i] != '\t') {
            return absl::InvalidArgumentError(
                absl::StrCat("survey file '", source_name, "' line ", line,
                             ": unexpected character after a closing quote"));
          }
          ++i;
        }
      } else {
        while (i < n && text[i] != ',' && text[i] != '\n' &&
               !(text[i] == '\r' && (i + 1 == n || text[i + 1] == '\n'))) {
          field.push_back(text[i]);
          ++i;
        }
      }
      record.fields.push_back(field);
      if (i >= n) {
        end_of_record = true;
      } else if (text[i] == ',') {
        ++i;
      } else {
        if (text[i] == '\r') ++i;
        if (i < n && text[i] == '\n') {
          ++i;
          ++line;
        }
        end_of_record = true;
      }
    }
    records.push_back(std::move(record));
  }
  return records;
}

}  // namespace

const std::string& GenderName(Gender gender) {
  static const std::string female = "female", male = "male";
  return gender == Gender::kMale ? male : female;
}

absl::StatusOr<Gender> ParseGender(std::string_view text) {
  const std::string lower = ToLower(Trim(text));
  if (lower == "female" || lower == "f" || lower == "woman") return Gender::kFemale;
  if (lower == "male" || lower == "m" || lower == "man") return Gender::kMale;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown gender '", std::string(text), "': expected 'female' or 'male'"));
}

const std::vector<std::string>& AnsurMeasurementNames() {
  static const std::vector<std::string> names = {
      "abdominalextensiondepthsitting",
      "acromialheight",
      "acromionradialelength",
      "anklecircumference",
      "axillaheight",
      "balloffootcircumference",
      "balloffootlength",
      "biacromialbreadth",
      "bicepscircumferenceflexed",
      "bicristalbreadth",
      "bideltoidbreadth",
      "bimalleolarbreadth",
      "bitragionchinarc",
      "bitragionsubmandibulararc",
      "bizygomaticbreadth",
      "buttockcircumference",
      "buttockdepth",
      "buttockheight",
      "buttockkneelength",
      "buttockpopliteallength",
      "calfcircumference",
      "cervicaleheight",
      "chestbreadth",
      "chestcircumference",
      "chestdepth",
      "chestheight",
      "crotchheight",
      "crotchlengthomphalion",
      "crotchlengthposterioromphalion",
      "earbreadth",
      "earlength",
      "earprotrusion",
      "elbowrestheight",
      "eyeheightsitting",
      "footbreadthhorizontal",
      "footlength",
      "forearmcenterofgriplength",
      "forearmcircumferenceflexed",
      "forearmforearmbreadth",
      "forearmhandlength",
      "functionalleglength",
      "handbreadth",
      "handcircumference",
      "handlength",
      "headbreadth",
      "headcircumference",
      "headlength",
      "heelanklecircumference",
      "heelbreadth",
      "hipbreadth",
      "hipbreadthsitting",
      "iliocristaleheight",
      "interpupillarybreadth",
      "interscyei",
      "interscyeii",
      "kneeheightmidpatella",
      "kneeheightsitting",
      "lateralfemoralepicondyleheight",
      "lateralmalleolusheight",
      "lowerthighcircumference",
      "mentonsellionlength",
      "neckcircumference",
      "neckcircumferencebase",
      "overheadfingertipreachsitting",
      "palmlength",
      "poplitealheight",
      "radialestylionlength",
      "shouldercircumference",
      "shoulderelbowlength",
      "shoulderlength",
      "sittingheight",
      "sleevelengthspinewrist",
      "sleeveoutseam",
      "span",
      "stature",
      "suprasternaleheight",
      "tenthribheight",
      "thighcircumference",
      "thighclearance",
      "thumbtipreach",
      "tibialheight",
      "tragiontopofhead",
      "trochanterionheight",
      "verticaltrunkcircumferenceusa",
      "waistbacklength",
      "waistbreadth",
      "waistcircumference",
      "waistdepth",
      "waistfrontlengthsitting",
      "waistheightomphalion",
      "weightkg",
      "wristcircumference",
      "wristheight",
  };
  return names;
}

bool IsAnsurMeasurement(std::string_view name) {
  const auto& names = AnsurMeasurementNames();
  return std::binary_search(names.begin(), names.end(), name,
                            [](std::string_view a, std::string_view b) { return a < b; });
}

const std::string& MeasurementUnit(std::string_view name) {
  static const std::string kg = "kg", mm = "mm";
  return name == "weightkg" ? kg : mm;
}

double AnsurFileScale(std::string_view name) {
  return (name == "weightkg" || name == "interpupillarybreadth") ? 0.1 : 1.0;
}

int SurveyTable::ColumnIndex(std::string_view name) const {
  for (size_t c = 0; c < columns.size(); ++c) {
    if (columns[c] == name) return static_cast<int>(c);
  }
  return -1;
}

SurveyTable SurveyTable::SelectRows(const std::vector<int>& rows) const {
  SurveyTable out;
  out.gender = gender;
  out.columns = columns;
  out.values.resize(static_cast<Eigen::Index>(rows.size()), values.cols());
  out.subject_ids.reserve(rows.size());
  for (size_t r = 0; r < rows.size(); ++r) {
    out.values.row(static_cast<Eigen::Index>(r)) = values.row(rows[r]);
    out.subject_ids.push_back(rows[r] < static_cast<int>(subject_ids.size()) ? subject_ids[rows[r]]
                                                                             : std::string());
  }
  return out;
}

absl::StatusOr<SurveyTable> ParseAnsurCsv(std::string_view text, Gender gender,
                                          const std::string& source_name) {
  auto records_or = SplitCsv(text, source_name);
  if (!records_or.ok()) return records_or.status();
  const std::vector<CsvRecord>& records = *records_or;
  auto error = [&](int line, const std::string& why) {
    return absl::InvalidArgumentError(
        absl::StrCat("survey file '", source_name, "' line ", line, ": ", why));
  };
  if (records.empty()) return error(1, "empty file (no header row)");
  const CsvRecord& header = records.front();

  SurveyTable table;
  table.gender = gender;
  std::vector<int> field_of_column;  // CSV field index of each kept measurement
  std::vector<double> scale_of_column;
  int id_field = -1;
  int gender_field = -1;
  std::set<std::string> seen;
  for (size_t f = 0; f < header.fields.size(); ++f) {
    const std::string name = ToLower(Trim(header.fields[f]));
    if (name == "subjectid" && id_field < 0) {
      id_field = static_cast<int>(f);
      continue;
    }
    if (name == "gender" && gender_field < 0) {
      gender_field = static_cast<int>(f);
      continue;
    }
    if (!IsAnsurMeasurement(name)) continue;
    if (!seen.insert(name).second) {
      return error(header.line, absl::StrCat("measurement column '", name, "' appears twice"));
    }
    table.columns.push_back(name);
    field_of_column.push_back(static_cast<int>(f));
    scale_of_column.push_back(AnsurFileScale(name));
  }
  if (table.columns.empty()) {
    return error(header.line, "the header names no ANSUR II measurement column");
  }
  const size_t num_rows = records.size() - 1;
  if (num_rows == 0) return error(header.line, "no data rows after the header");

  table.values.resize(static_cast<Eigen::Index>(num_rows),
                      static_cast<Eigen::Index>(table.columns.size()));
  table.subject_ids.reserve(num_rows);
  for (size_t r = 0; r < num_rows; ++r) {
    const CsvRecord& record = records[r + 1];
    if (record.fields.size() != header.fields.size()) {
      return error(record.line, absl::StrCat("expected ", header.fields.size(), " fields, found ",
                                             record.fields.size()));
    }
    if (gender_field >= 0) {
      auto row_gender = ParseGender(record.fields[gender_field]);
      if (!row_gender.ok() || *row_gender != gender) {
        return error(record.line, absl::StrCat("Gender is '", record.fields[gender_field],
                                               "' in a ", GenderName(gender), " survey file"));
      }
    }
    table.subject_ids.push_back(id_field >= 0 ? std::string(Trim(record.fields[id_field]))
                                              : std::string());
    for (size_t c = 0; c < table.columns.size(); ++c) {
      const std::string& field = record.fields[field_of_column[c]];
      double value = 0.0;
      if (!ParseDouble(field, value)) {
        return error(record.line, Trim(field).empty()
                                      ? absl::StrCat("missing value of '", table.columns[c], "'")
                                      : absl::StrCat("value '", field, "' of '", table.columns[c],
                                                     "' is not a finite number"));
      }
      table.values(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) =
          value * scale_of_column[c];
    }
  }
  return table;
}

absl::StatusOr<SurveyTable> ReadAnsurCsv(const std::string& path, Gender gender) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open survey file '", path, "'"));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return absl::DataLossError(absl::StrCat("error reading survey file '", path, "'"));
  return ParseAnsurCsv(buffer.str(), gender, path);
}

absl::StatusOr<AnthropometricSurvey> AnthropometricSurvey::Create(std::vector<SurveyTable> tables) {
  if (tables.empty()) return absl::InvalidArgumentError("a survey needs at least one table");
  AnthropometricSurvey survey;
  survey.names_ = tables.front().columns;
  survey.tables_.resize(kNumGenders);
  survey.present_.assign(kNumGenders, false);
  for (SurveyTable& table : tables) {
    const int g = static_cast<int>(table.gender);
    if (g < 0 || g >= kNumGenders) return absl::InvalidArgumentError("survey table: bad gender");
    if (survey.present_[g]) {
      return absl::InvalidArgumentError(
          absl::StrCat("two survey tables for gender ", GenderName(table.gender)));
    }
    if (table.columns != survey.names_) {
      return absl::InvalidArgumentError(
          absl::StrCat("the ", GenderName(table.gender),
                       " survey table has different measurement columns than the ",
                       GenderName(tables.front().gender), " one"));
    }
    if (table.values.cols() != static_cast<Eigen::Index>(table.columns.size())) {
      return absl::InvalidArgumentError("survey table: value matrix does not match its columns");
    }
    survey.present_[g] = true;
    survey.tables_[g] = std::move(table);
  }
  return survey;
}

int AnthropometricSurvey::MeasurementIndex(std::string_view name) const {
  for (size_t c = 0; c < names_.size(); ++c) {
    if (names_[c] == name) return static_cast<int>(c);
  }
  return -1;
}

bool AnthropometricSurvey::has(Gender gender) const {
  const int g = static_cast<int>(gender);
  return g >= 0 && g < kNumGenders && present_[g];
}

const SurveyTable& AnthropometricSurvey::table(Gender gender) const {
  return tables_[static_cast<int>(gender)];
}

absl::StatusOr<AnthropometricSurvey> LoadAnsur(const std::string& dir) {
  auto female = ReadAnsurCsv(dir + "/ANSUR_II_FEMALE_train.csv", Gender::kFemale);
  if (!female.ok()) return female.status();
  auto male = ReadAnsurCsv(dir + "/ANSUR_II_MALE_train.csv", Gender::kMale);
  if (!male.ok()) return male.status();
  std::vector<SurveyTable> tables;
  tables.push_back(*std::move(female));
  tables.push_back(*std::move(male));
  return AnthropometricSurvey::Create(std::move(tables));
}

}  // namespace tryon::body

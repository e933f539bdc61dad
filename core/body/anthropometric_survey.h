#pragma once
// ANSUR II anthropometric survey (US Army, 2012 public release) as training data for measurement
// prediction. A `*_train.csv` file has a header row naming its columns: the subject id, the 93
// measurements (lower-case ANSUR II names such as `stature`, `chestcircumference`), then
// demographic fields (Gender, Date, ..., WritingPreference). Columns are found by header name
// (case-insensitive), so their order does not matter and unknown columns are ignored.
//
// Units. ANSUR II records lengths in millimetres, with two exceptions that are converted on load
// so that every value the project handles has a natural unit:
//   - `weightkg` is stored in tenths of a kilogram; it is exposed in KILOGRAMS (file value / 10).
//   - `interpupillarybreadth` is stored in tenths of a millimetre (female mean 617 = 61.7 mm);
//     it is exposed in millimetres (file value / 10).
// Everything else is in millimetres as in the file. MeasurementUnit() names the unit.

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace tryon::body {

enum class Gender { kFemale = 0, kMale = 1 };
inline constexpr int kNumGenders = 2;

// "female" / "male".
const std::string& GenderName(Gender gender);
// Accepts "female"/"male" (also "f"/"m", "woman"/"man"), any letter case. INVALID_ARGUMENT
// otherwise.
absl::StatusOr<Gender> ParseGender(std::string_view text);

// The 93 ANSUR II measurement column names, in the files' (alphabetical) order.
const std::vector<std::string>& AnsurMeasurementNames();
// True if `name` (exact, lower case) is one of AnsurMeasurementNames().
bool IsAnsurMeasurement(std::string_view name);
// "kg" for weightkg, "mm" for every other measurement.
const std::string& MeasurementUnit(std::string_view name);
// The factor applied to the file's value on load: 0.1 for weightkg and interpupillarybreadth, 1
// otherwise.
double AnsurFileScale(std::string_view name);

// The measurement rows of one gender.
struct SurveyTable {
  Gender gender = Gender::kFemale;
  std::vector<std::string> columns;      // measurement names, in file order
  std::vector<std::string> subject_ids;  // one per row ("" when the file has no id column)
  Eigen::MatrixXd values;                // subjects x columns, in MeasurementUnit() units

  int num_subjects() const { return static_cast<int>(values.rows()); }
  int num_measurements() const { return static_cast<int>(values.cols()); }
  // Index of a column, or -1.
  int ColumnIndex(std::string_view name) const;
  // The rows at `rows` (each in [0, num_subjects())), in that order.
  SurveyTable SelectRows(const std::vector<int>& rows) const;
};

// Parses ANSUR II CSV text (RFC 4180: fields may be quoted, "" inside quotes is a quote, quoted
// fields may hold commas and line breaks; LF or CRLF line ends; a UTF-8 byte-order mark and blank
// lines are ignored). Keeps every column whose header is an ANSUR II measurement name; the first
// column whose header is `subjectid` (any case) is the subject id. If a `Gender` column is present
// each row's value must be `gender`. INVALID_ARGUMENT, naming `source_name` and the 1-based line,
// for: a row with a different number of fields than the header, an empty or non-numeric
// measurement, a duplicated measurement column, a row of the other gender, an unterminated quote,
// a header without any measurement column, or no data rows.
absl::StatusOr<SurveyTable> ParseAnsurCsv(std::string_view text, Gender gender,
                                          const std::string& source_name);

// Reads and parses a CSV file; NOT_FOUND when it cannot be opened.
absl::StatusOr<SurveyTable> ReadAnsurCsv(const std::string& path, Gender gender);

// The survey: one table per gender (either may be absent), all with the same columns.
class AnthropometricSurvey {
 public:
  // INVALID_ARGUMENT if two tables have the same gender, the column lists differ, or `tables` is
  // empty.
  static absl::StatusOr<AnthropometricSurvey> Create(std::vector<SurveyTable> tables);

  const std::vector<std::string>& measurement_names() const { return names_; }
  int num_measurements() const { return static_cast<int>(names_.size()); }
  // Index of a measurement in measurement_names(), or -1.
  int MeasurementIndex(std::string_view name) const;

  bool has(Gender gender) const;
  // The table of `gender`; has(gender) must hold.
  const SurveyTable& table(Gender gender) const;

 private:
  std::vector<std::string> names_;
  std::vector<SurveyTable> tables_;  // indexed by Gender; empty table (no columns) when absent
  std::vector<bool> present_;
};

// Loads `dir`/ANSUR_II_FEMALE_train.csv and `dir`/ANSUR_II_MALE_train.csv.
absl::StatusOr<AnthropometricSurvey> LoadAnsur(const std::string& dir);

}  // namespace tryon::body

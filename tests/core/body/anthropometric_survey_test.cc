#include "core/body/anthropometric_survey.h"

#include <algorithm>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/test_data.h"

namespace tryon::body {
namespace {

using ::testing::HasSubstr;

TEST(SurveyGender, ParsesNamesInAnyCase) {
  EXPECT_EQ(*ParseGender("female"), Gender::kFemale);
  EXPECT_EQ(*ParseGender(" Female "), Gender::kFemale);
  EXPECT_EQ(*ParseGender("MALE"), Gender::kMale);
  EXPECT_EQ(*ParseGender("m"), Gender::kMale);
  const auto bad = ParseGender("other");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bad.status().message(), HasSubstr("other"));
  EXPECT_EQ(GenderName(Gender::kFemale), "female");
  EXPECT_EQ(GenderName(Gender::kMale), "male");
}

TEST(SurveyNames, CatalogueHas93SortedAnsurColumns) {
  const auto& names = AnsurMeasurementNames();
  EXPECT_EQ(names.size(), 93u);
  EXPECT_TRUE(std::is_sorted(names.begin(), names.end()));
  EXPECT_TRUE(IsAnsurMeasurement("stature"));
  EXPECT_TRUE(IsAnsurMeasurement("weightkg"));
  EXPECT_FALSE(IsAnsurMeasurement("Gender"));
  EXPECT_FALSE(IsAnsurMeasurement("Heightin"));
  EXPECT_EQ(MeasurementUnit("weightkg"), "kg");
  EXPECT_EQ(MeasurementUnit("stature"), "mm");
  EXPECT_DOUBLE_EQ(AnsurFileScale("weightkg"), 0.1);
  EXPECT_DOUBLE_EQ(AnsurFileScale("interpupillarybreadth"), 0.1);
  EXPECT_DOUBLE_EQ(AnsurFileScale("stature"), 1.0);
}

TEST(SurveyParse, ReadsColumnsByHeaderWithQuotesCrlfAndBom) {
  // Columns in a different order than the real files, a quoted demographic with a comma and a
  // line break, a quoted number, CRLF line ends, a blank line and a byte-order mark.
  const std::string text =
      "\xEF\xBB\xBFstature,Installation,SubjectId,weightkg,Gender,Heightin\r\n"
      "1650,\"Fort \"\"Hood\"\", TX\",7,655,Female,65\r\n"
      "\r\n"
      "\"1702\",\"two\nlines\",8,\"700\",female,67\r\n";
  auto table = ParseAnsurCsv(text, Gender::kFemale, "inline");
  ASSERT_TRUE(table.ok()) << table.status();
  EXPECT_EQ(table->gender, Gender::kFemale);
  ASSERT_EQ(table->columns, (std::vector<std::string>{"stature", "weightkg"}));
  ASSERT_EQ(table->num_subjects(), 2);
  EXPECT_EQ(table->subject_ids, (std::vector<std::string>{"7", "8"}));
  EXPECT_DOUBLE_EQ(table->values(0, 0), 1650.0);
  EXPECT_DOUBLE_EQ(table->values(0, 1), 65.5);  // tenths of a kg -> kg
  EXPECT_DOUBLE_EQ(table->values(1, 0), 1702.0);
  EXPECT_DOUBLE_EQ(table->values(1, 1), 70.0);
  EXPECT_EQ(table->ColumnIndex("weightkg"), 1);
  EXPECT_EQ(table->ColumnIndex("Heightin"), -1);

  const SurveyTable picked = table->SelectRows({1});
  ASSERT_EQ(picked.num_subjects(), 1);
  EXPECT_EQ(picked.subject_ids[0], "8");
  EXPECT_DOUBLE_EQ(picked.values(0, 0), 1702.0);
}

TEST(SurveyParse, HeaderNamesAreCaseInsensitive) {
  auto table =
      ParseAnsurCsv("subjectid,Stature,WAISTCIRCUMFERENCE\n1,1600,800\n", Gender::kMale, "inline");
  ASSERT_TRUE(table.ok()) << table.status();
  EXPECT_EQ(table->columns, (std::vector<std::string>{"stature", "waistcircumference"}));
}

void ExpectError(const std::string& text, const std::string& fragment) {
  auto table = ParseAnsurCsv(text, Gender::kFemale, "bad.csv");
  ASSERT_FALSE(table.ok()) << "accepted: " << text;
  EXPECT_EQ(table.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(table.status().message(), HasSubstr("bad.csv"));
  EXPECT_THAT(table.status().message(), HasSubstr(fragment)) << table.status();
}

TEST(SurveyParse, ErrorsNameTheLine) {
  ExpectError("stature,weightkg\n1600,600\n1700\n", "line 3: expected 2 fields, found 1");
  ExpectError("stature,weightkg\n1600,600\n1700,abc\n", "line 3: value 'abc' of 'weightkg'");
  ExpectError("stature,weightkg\n1600,\n", "line 2: missing value of 'weightkg'");
  ExpectError("stature,weightkg\n1600,inf\n", "line 2");
  // A quoted field spanning lines moves the line count on.
  ExpectError("stature,Branch\n1600,\"a\nb\"\n1700,x,y\n", "line 4: expected 2 fields");
  ExpectError("stature,Gender\n1600,Female\n1700,Male\n", "line 3: Gender is 'Male'");
  ExpectError("stature,Branch\n1600,\"open\n", "line 2: unterminated quoted field");
  ExpectError("stature,Branch\n1600,\"x\"y\n", "line 2: unexpected character");
  ExpectError("Gender,Age\nFemale,30\n", "line 1: the header names no ANSUR II measurement");
  ExpectError("stature,Stature\n1600,1600\n", "line 1: measurement column 'stature' appears twice");
  ExpectError("stature,weightkg\n", "no data rows");
  ExpectError("", "empty file");
}

TEST(SurveyParse, MissingFileIsNotFound) {
  auto table = ReadAnsurCsv("/nonexistent/ansur.csv", Gender::kFemale);
  ASSERT_FALSE(table.ok());
  EXPECT_EQ(table.status().code(), absl::StatusCode::kNotFound);
}

TEST(SurveyCreate, RejectsMismatchedTables) {
  auto female = ParseAnsurCsv("stature,weightkg\n1600,600\n", Gender::kFemale, "f");
  auto male = ParseAnsurCsv("stature\n1700\n", Gender::kMale, "m");
  ASSERT_TRUE(female.ok() && male.ok());
  EXPECT_EQ(AnthropometricSurvey::Create({*female, *male}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(AnthropometricSurvey::Create({*female, *female}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(AnthropometricSurvey::Create({}).status().code(), absl::StatusCode::kInvalidArgument);
  auto only_female = AnthropometricSurvey::Create({*female});
  ASSERT_TRUE(only_female.ok());
  EXPECT_TRUE(only_female->has(Gender::kFemale));
  EXPECT_FALSE(only_female->has(Gender::kMale));
  EXPECT_EQ(only_female->MeasurementIndex("weightkg"), 1);
  EXPECT_EQ(only_female->MeasurementIndex("span"), -1);
}

TEST(AnsurSurvey, LoadsBothTrainFiles) {
  TRYON_REQUIRE_DATA("ansur2/ANSUR_II_FEMALE_train.csv");
  TRYON_REQUIRE_DATA("ansur2/ANSUR_II_MALE_train.csv");
  auto survey = LoadAnsur(tryon::testing::DataPath("ansur2"));
  ASSERT_TRUE(survey.ok()) << survey.status();
  EXPECT_EQ(survey->num_measurements(), 93);
  EXPECT_EQ(survey->measurement_names(), AnsurMeasurementNames());
  ASSERT_TRUE(survey->has(Gender::kFemale));
  ASSERT_TRUE(survey->has(Gender::kMale));
  const SurveyTable& female = survey->table(Gender::kFemale);
  const SurveyTable& male = survey->table(Gender::kMale);
  EXPECT_EQ(female.num_subjects(), 1589);
  EXPECT_EQ(male.num_subjects(), 3266);
  EXPECT_EQ(female.num_measurements(), 93);
  // First and last rows (the male file spells its id column `subjectid`).
  const int stature = female.ColumnIndex("stature");
  const int weight = female.ColumnIndex("weightkg");
  const int ipd = female.ColumnIndex("interpupillarybreadth");
  EXPECT_EQ(female.subject_ids.front(), "10037");
  EXPECT_DOUBLE_EQ(female.values(0, stature), 1560.0);
  EXPECT_DOUBLE_EQ(female.values(0, weight), 65.7);
  EXPECT_DOUBLE_EQ(female.values(0, ipd), 64.5);
  EXPECT_EQ(female.subject_ids.back(), "920103");
  EXPECT_DOUBLE_EQ(female.values(1588, stature), 1641.0);
  EXPECT_EQ(male.subject_ids.front(), "10027");
  EXPECT_DOUBLE_EQ(male.values(0, stature), 1776.0);
  EXPECT_DOUBLE_EQ(male.values(0, weight), 81.5);
  // Plausible units after conversion: adult weights in kg, interpupillary breadth in mm.
  EXPECT_NEAR(female.values.col(weight).mean(), 67.8, 0.1);
  EXPECT_NEAR(male.values.col(weight).mean(), 85.6, 0.1);
  EXPECT_NEAR(female.values.col(ipd).mean(), 61.7, 0.1);
  EXPECT_GT(female.values.minCoeff(), 0.0);
  EXPECT_GT(male.values.minCoeff(), 0.0);
}

TEST(AnsurSurvey, MissingDirectoryIsNotFound) {
  auto survey = LoadAnsur("/nonexistent/ansur2");
  ASSERT_FALSE(survey.ok());
  EXPECT_EQ(survey.status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace tryon::body

#include "formats/csv_importer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "formats/csv_writer.h"
#include "formats/import_error.h"
#include "formats/line_reader.h"

namespace pedonav::formats {
namespace {

using core::Sensor;
using namespace std::string_literals;

CsvStream read(const std::string& text, const CsvOptions& options = {}) {
  return read_csv({text, "data.csv"}, Sensor::kAccelerometer, options);
}

// A file read as the command line reads one: whole, named by its path.
CsvStream read_file(const std::string& path, Sensor sensor) {
  const std::string bytes = read_input_file(path);
  return read_csv({bytes, path}, sensor, {});
}

// The ImportError that reading text throws; the test fails when it throws none.
ImportError read_error(const std::string& text, const CsvOptions& options = {}) {
  try {
    read(text, options);
  } catch (const ImportError& error) {
    return error;
  }
  ADD_FAILURE() << "expected an ImportError for:\n" << text.substr(0, 200);
  return {"", 0, ""};
}

::testing::AssertionResult contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << text << "' does not contain '" << part << "'";
}

CsvOptions with_unit(TimeUnit unit) {
  CsvOptions options;
  options.time_unit = unit;
  return options;
}

CsvOptions with_columns(const std::string& columns) {
  CsvOptions options;
  options.columns = columns;
  return options;
}

std::string temp_path(const std::string& name) {
  return (std::filesystem::path(::testing::TempDir()) / name).string();
}

TEST(ImportErrorTest, WhatNamesFileLineAndReason) {
  const ImportError error("walk.csv", 17, "field 3 ('abc') is not a number");
  EXPECT_STREQ(error.what(), "walk.csv:17: field 3 ('abc') is not a number");
  EXPECT_EQ(error.file(), "walk.csv");
  EXPECT_EQ(error.line(), 17U);
  EXPECT_EQ(error.reason(), "field 3 ('abc') is not a number");
}

TEST(ImportErrorTest, WhatOmitsLineWhenItConcernsTheWholeFile) {
  const ImportError error("walk.csv", 0, "no samples");
  EXPECT_STREQ(error.what(), "walk.csv: no samples");
  EXPECT_EQ(error.line(), 0U);
}

TEST(TimeUnitTest, ParsesEveryUnitByItsName) {
  for (const TimeUnit unit : {TimeUnit::kSeconds, TimeUnit::kMilliseconds, TimeUnit::kMicroseconds,
                              TimeUnit::kNanoseconds}) {
    EXPECT_EQ(parse_time_unit(time_unit_name(unit)), unit) << time_unit_name(unit);
  }
  EXPECT_EQ(time_unit_name(TimeUnit::kSeconds), "s");
  EXPECT_EQ(time_unit_name(TimeUnit::kMilliseconds), "ms");
  EXPECT_EQ(time_unit_name(TimeUnit::kMicroseconds), "us");
  EXPECT_EQ(time_unit_name(TimeUnit::kNanoseconds), "ns");
}

TEST(TimeUnitTest, RejectsUnknownNames) {
  for (const char* name : {"", "sec", "S", "MS", "seconds", "ns "}) {
    EXPECT_FALSE(parse_time_unit(name).has_value()) << name;
  }
}

TEST(CsvImporterTest, ReadsCommaSeparatedFileWithHeader) {
  const CsvStream stream = read("t,x,y,z\n0.00,1,2,3\n0.02,4,5,6.5\n0.04,7,8,9\n");
  ASSERT_EQ(stream.samples.size(), 3U);
  EXPECT_EQ(stream.samples[0].t_ns, 0);
  EXPECT_EQ(stream.samples[1].t_ns, 20'000'000);
  EXPECT_EQ(stream.samples[2].t_ns, 40'000'000);
  EXPECT_EQ(stream.samples[1].value, Eigen::Vector3d(4.0, 5.0, 6.5));
  const CsvReport& report = stream.report;
  EXPECT_EQ(report.delimiter, ',');
  EXPECT_TRUE(report.has_header);
  EXPECT_EQ(report.time_unit, TimeUnit::kSeconds);
  EXPECT_TRUE(report.time_unit_detected);
  EXPECT_EQ(report.samples, 3U);
  EXPECT_EQ(report.duplicate_timestamps, 0U);
  EXPECT_DOUBLE_EQ(report.median_rate_hz, 50.0);
  EXPECT_EQ(report.first_t_ns, 0);
  EXPECT_EQ(report.last_t_ns, 40'000'000);
}

TEST(CsvImporterTest, SetsTheGivenSensorOnEverySample) {
  const CsvStream stream =
      read_csv({"0.00,1,2,3\n0.01,4,5,6\n", "gyro.csv"}, Sensor::kGyroscope, {});
  ASSERT_EQ(stream.samples.size(), 2U);
  for (const core::Sample& sample : stream.samples) EXPECT_EQ(sample.sensor, Sensor::kGyroscope);
}

TEST(CsvImporterTest, DetectsSemicolonDelimiter) {
  const CsvStream stream = read("t;x;y;z\n0.00;1;2;3\n0.01;4;5;6\n");
  EXPECT_EQ(stream.report.delimiter, ';');
  ASSERT_EQ(stream.samples.size(), 2U);
  EXPECT_EQ(stream.samples[1].value, Eigen::Vector3d(4.0, 5.0, 6.0));
}

TEST(CsvImporterTest, DetectsTabDelimiter) {
  const CsvStream stream = read("0.00\t1\t2\t3\n0.01\t4\t5\t6\n");
  EXPECT_EQ(stream.report.delimiter, '\t');
  EXPECT_FALSE(stream.report.has_header);
  ASSERT_EQ(stream.samples.size(), 2U);
  EXPECT_EQ(stream.samples[0].value, Eigen::Vector3d(1.0, 2.0, 3.0));
}

TEST(CsvImporterTest, DetectsRunsOfSpacesAndIgnoresTrailingSpace) {
  // Navigine's layout: unix milliseconds, values separated by spaces, a trailing space.
  const CsvStream stream = read(
      "1533317639576 -1.45558 1.28123 10.8479 \n"
      "1533317639585   -1.3853 0.886899  10.9638 \n"
      "1533317639595 -1.09027 0.721811 10.6169 \n");
  EXPECT_EQ(stream.report.delimiter, ' ');
  EXPECT_EQ(stream.report.time_unit, TimeUnit::kMilliseconds);
  ASSERT_EQ(stream.samples.size(), 3U);
  EXPECT_EQ(stream.samples[1].t_ns, 1'533'317'639'585'000'000);
  EXPECT_EQ(stream.samples[1].value, Eigen::Vector3d(-1.3853, 0.886899, 10.9638));
}

TEST(CsvImporterTest, ToleratesSpacesAroundFields) {
  const CsvStream stream = read("  t , x , y , z \n 0.00 , 1 ,2,  3\n0.01,4 , 5 ,6  \n");
  EXPECT_EQ(stream.report.delimiter, ',');
  EXPECT_TRUE(stream.report.has_header);
  ASSERT_EQ(stream.samples.size(), 2U);
  EXPECT_EQ(stream.samples[0].value, Eigen::Vector3d(1.0, 2.0, 3.0));
  EXPECT_EQ(stream.samples[1].value, Eigen::Vector3d(4.0, 5.0, 6.0));
}

TEST(CsvImporterTest, ToleratesWindowsLineEnds) {
  const CsvStream stream = read("t,x,y,z\r\n0.00,1,2,3\r\n\r\n0.01,4,5,6\r\n");
  ASSERT_EQ(stream.samples.size(), 2U);
  EXPECT_EQ(stream.samples[1].t_ns, 10'000'000);
  EXPECT_EQ(stream.samples[1].value, Eigen::Vector3d(4.0, 5.0, 6.0));
  const ImportError error = read_error("t,x,y,z\r\n0.00,1,2,3\r\n0.01,4,5,x\r\n");
  EXPECT_EQ(error.reason(), "field 4 ('x') is not a number; expected t,x,y,z");
}

TEST(CsvImporterTest, SkipsUtf8ByteOrderMark) {
  const CsvStream stream = read("\xEF\xBB\xBFt,x,y,z\n0.00,1,2,3\n0.01,4,5,6\n");
  EXPECT_TRUE(stream.report.has_header);
  ASSERT_EQ(stream.samples.size(), 2U);
  EXPECT_EQ(stream.samples[0].value, Eigen::Vector3d(1.0, 2.0, 3.0));
}

TEST(CsvImporterTest, SkipsCommentAndBlankLinesAnywhere) {
  const CsvStream stream = read(
      "# recorded by a phone\n"
      "% another comment style\n"
      "\n"
      "t,x,y,z\n"
      "0.00,1,2,3\n"
      "   \n"
      "  # a comment between samples\n"
      "0.01,4,5,6\n"
      "%\n");
  EXPECT_TRUE(stream.report.has_header);
  ASSERT_EQ(stream.samples.size(), 2U);
  EXPECT_EQ(stream.samples[1].value, Eigen::Vector3d(4.0, 5.0, 6.0));
}

TEST(CsvImporterTest, CountsSkippedLinesInErrorLineNumbers) {
  const ImportError error = read_error("# comment\n\nt,x,y,z\n0.00,1,2,3\n# c\n0.01,4,5,oops\n");
  EXPECT_EQ(error.line(), 6U);
}

TEST(CsvImporterTest, TreatsAnAllNumericFirstLineAsData) {
  const CsvStream stream = read("0.00,1,2,3\n0.01,4,5,6\n");
  EXPECT_FALSE(stream.report.has_header);
  ASSERT_EQ(stream.samples.size(), 2U);
  EXPECT_EQ(stream.samples[0].value, Eigen::Vector3d(1.0, 2.0, 3.0));
}

TEST(CsvImporterTest, MapsSensorLoggerHeaderByNameInZyxOrder) {
  const CsvStream stream = read(
      "time,seconds_elapsed,z,y,x\n"
      "1610799669641617700,0.0,0.3,0.2,0.1\n"
      "1610799669651630300,0.01,0.6,0.5,0.4\n");
  EXPECT_EQ(stream.report.time_unit, TimeUnit::kNanoseconds);
  ASSERT_EQ(stream.samples.size(), 2U);
  EXPECT_EQ(stream.samples[0].t_ns, 1'610'799'669'641'617'700);
  EXPECT_EQ(stream.samples[0].value, Eigen::Vector3d(0.1, 0.2, 0.3));
  EXPECT_EQ(stream.samples[1].value, Eigen::Vector3d(0.4, 0.5, 0.6));
}

TEST(CsvImporterTest, NamesHeaderLayoutInFieldErrors) {
  const ImportError error = read_error("time,z,y,x\n1,0.3,0.2,0.1\n2,0.6,bad,0.4\n");
  EXPECT_EQ(error.line(), 3U);
  EXPECT_EQ(error.reason(), "field 3 ('bad') is not a number; expected t,z,y,x");
}

TEST(CsvImporterTest, MapsHeaderNamesCaseInsensitively) {
  const CsvStream stream = read("X;Timestamp;Z;Y\n1;0.00;3;2\n4;0.01;6;5\n");
  ASSERT_EQ(stream.samples.size(), 2U);
  EXPECT_EQ(stream.samples[1].t_ns, 10'000'000);
  EXPECT_EQ(stream.samples[1].value, Eigen::Vector3d(4.0, 5.0, 6.0));
}

TEST(CsvImporterTest, FallsBackToPositionalColumnsWhenHeaderDoesNotNameAxes) {
  const CsvStream stream = read("a,b,c,d,e\n0.00,1,2,3,99\n0.01,4,5,6,99\n");
  EXPECT_TRUE(stream.report.has_header);
  ASSERT_EQ(stream.samples.size(), 2U);
  EXPECT_EQ(stream.samples[0].value, Eigen::Vector3d(1.0, 2.0, 3.0));
}

TEST(CsvImporterTest, IgnoresExtraFieldsPositionally) {
  // Oxford validation layout: t_ns, ax, ay, az, then three step counters.
  const CsvStream stream = read(
      "1012461540465,0.0,0.0,0.0,0,0,0\n"
      "1012471532132,0.48243165,2.4528596,4.9643774,0,0,0\n"
      "1012481523070,0.80445176,3.9839516,7.908048,0,1,0\n");
  EXPECT_EQ(stream.report.time_unit, TimeUnit::kNanoseconds);
  ASSERT_EQ(stream.samples.size(), 3U);
  EXPECT_EQ(stream.samples[0].t_ns, 1'012'461'540'465);
  EXPECT_EQ(stream.samples[0].value, Eigen::Vector3d::Zero());
  EXPECT_EQ(stream.samples[2].value, Eigen::Vector3d(0.80445176, 3.9839516, 7.908048));
}

TEST(CsvImporterTest, AppliesColumnMappingWithIgnoredField) {
  // Oxford optimisation layout: t_ns, accuracy, ax, ay, az.
  const CsvStream stream = read(
      "376184715063,3,-0.35075054,5.674258,8.480263\n"
      "376194710427,3,-0.4201824,5.804742,8.301894\n",
      with_columns("t,_,x,y,z"));
  ASSERT_EQ(stream.samples.size(), 2U);
  EXPECT_EQ(stream.samples[0].value, Eigen::Vector3d(-0.35075054, 5.674258, 8.480263));
  const ImportError error = read_error("1,3,0.1,0.2,0.3\n2,3,0.1,0.2\n", with_columns("t,_,x,y,z"));
  EXPECT_EQ(error.reason(), "found 4 fields; expected at least 5 (t,_,x,y,z)");
}

TEST(CsvImporterTest, ColumnsOptionOverridesHeaderNames) {
  CsvOptions options = with_columns("t,z,y,x");
  const CsvStream stream = read("t,x,y,z\n0.00,1,2,3\n0.01,4,5,6\n", options);
  EXPECT_TRUE(stream.report.has_header);
  ASSERT_EQ(stream.samples.size(), 2U);
  EXPECT_EQ(stream.samples[0].value, Eigen::Vector3d(3.0, 2.0, 1.0));
}

TEST(CsvImporterTest, RejectsInvalidColumnsOption) {
  for (const char* columns : {"t,x,y", "t,x,y,y,z", "t,x,y,w", "tx,y,z", "x,y,z,_"}) {
    const ImportError error = read_error("0.00,1,2,3\n0.01,4,5,6\n", with_columns(columns));
    EXPECT_EQ(error.line(), 0U) << columns;
    EXPECT_TRUE(contains(error.reason(), "invalid columns '" + std::string(columns) + "'"));
    EXPECT_TRUE(contains(error.reason(), "t,_,x,y,z"));
  }
}

TEST(CsvImporterTest, SkipsFirstLinesUnread) {
  // Navigine's first line holds the step count and length, not a sample.
  const std::string text = "33 0.9\n1533316797050 -0.9 1.6 8.8\n1533316797060 -0.8 1.7 8.2\n";
  CsvOptions options;
  options.skip_lines = 1;
  const CsvStream stream = read(text, options);
  ASSERT_EQ(stream.samples.size(), 2U);
  EXPECT_EQ(stream.samples[0].t_ns, 1'533'316'797'050'000'000);
  EXPECT_FALSE(stream.report.has_header);

  const ImportError error = read_error(text);
  EXPECT_EQ(error.line(), 1U);
  EXPECT_EQ(error.reason(), "found 2 fields; expected at least 4 (t,x,y,z)");
}

TEST(CsvImporterTest, CountsSkippedLinesInLineNumbers) {
  CsvOptions options;
  options.skip_lines = 2;
  const ImportError error = read_error("junk \0 line\nmore junk\n0.00,1,2,3\n0.01,4,5\n"s, options);
  EXPECT_EQ(error.line(), 4U);
}

TEST(CsvImporterTest, KeepsInt64NanosecondTimestampsExact) {
  // Both above 2^53, odd: a double would round them.
  const CsvStream stream = read("1610799669641617701,1,2,3\n1610799669651617703,4,5,6\n");
  ASSERT_EQ(stream.samples.size(), 2U);
  EXPECT_EQ(stream.samples[0].t_ns, 1'610'799'669'641'617'701);
  EXPECT_EQ(stream.samples[1].t_ns, 1'610'799'669'651'617'703);
  EXPECT_EQ(stream.report.last_t_ns, 1'610'799'669'651'617'703);
}

TEST(CsvImporterTest, ReadsDecimalSecondsExactlyToTheNanosecond) {
  const CsvStream stream = read("1610799669.641617701,1,2,3\n1610799669.651617703,4,5,6\n");
  ASSERT_EQ(stream.samples.size(), 2U);
  EXPECT_EQ(stream.report.time_unit, TimeUnit::kSeconds);
  EXPECT_EQ(stream.samples[0].t_ns, 1'610'799'669'641'617'701);
  EXPECT_EQ(stream.samples[1].t_ns, 1'610'799'669'651'617'703);
}

TEST(CsvImporterTest, RoundsFractionalTimestampsToTheNearestNanosecond) {
  const CsvStream stream =
      read("0.0000000014,1,2,3\n0.0100000015,1,2,3\n12.5,1,2,3\n", with_unit(TimeUnit::kSeconds));
  ASSERT_EQ(stream.samples.size(), 3U);
  EXPECT_EQ(stream.samples[0].t_ns, 1);
  EXPECT_EQ(stream.samples[1].t_ns, 10'000'002);
  EXPECT_EQ(stream.samples[2].t_ns, 12'500'000'000);
  const CsvStream microseconds = read("1.5,0,0,0\n10000.25,0,0,0\n");
  EXPECT_EQ(microseconds.report.time_unit, TimeUnit::kMicroseconds);
  EXPECT_EQ(microseconds.samples[0].t_ns, 1'500);
  EXPECT_EQ(microseconds.samples[1].t_ns, 10'000'250);
}

TEST(CsvImporterTest, ReadsNegativeTimestamps) {
  const CsvStream stream =
      read("-1.25,1,2,3\n-0.5,1,2,3\n0,1,2,3\n", with_unit(TimeUnit::kSeconds));
  ASSERT_EQ(stream.samples.size(), 3U);
  EXPECT_EQ(stream.samples[0].t_ns, -1'250'000'000);
  EXPECT_EQ(stream.samples[1].t_ns, -500'000'000);
  EXPECT_EQ(stream.samples[2].t_ns, 0);
}

TEST(CsvImporterTest, ReadsExponentNotationAndPlusSigns) {
  // tyrex writes small values as -7.9345703E-4.
  const CsvStream stream = read("1.5e-2 -7.9345703E-4 +1.5 2\n2.5E-2 1e3 0 -0\n");
  ASSERT_EQ(stream.samples.size(), 2U);
  EXPECT_EQ(stream.samples[0].t_ns, 15'000'000);
  EXPECT_EQ(stream.samples[1].t_ns, 25'000'000);
  EXPECT_DOUBLE_EQ(stream.samples[0].value.x(), -7.9345703e-4);
  EXPECT_DOUBLE_EQ(stream.samples[0].value.y(), 1.5);
  EXPECT_DOUBLE_EQ(stream.samples[1].value.x(), 1000.0);
}

TEST(CsvImporterTest, DetectsTimeUnitFromMedianInterval) {
  struct Case {
    std::string step;  // interval between timestamps in file units
    TimeUnit unit;
    std::int64_t step_ns;
  };
  const std::vector<Case> cases = {{"0.01", TimeUnit::kSeconds, 10'000'000},
                                   {"0.25", TimeUnit::kSeconds, 250'000'000},
                                   {"0.0005", TimeUnit::kSeconds, 500'000},
                                   {"10", TimeUnit::kMilliseconds, 10'000'000},
                                   {"0.5", TimeUnit::kMilliseconds, 500'000},
                                   {"250", TimeUnit::kMilliseconds, 250'000'000},
                                   {"5000", TimeUnit::kMicroseconds, 5'000'000},
                                   {"20000000", TimeUnit::kNanoseconds, 20'000'000}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.step);
    const std::string text = "0,0,0,0\n" + c.step + ",0,0,0\n";
    const CsvStream stream = read(text);
    EXPECT_EQ(stream.report.time_unit, c.unit);
    EXPECT_TRUE(stream.report.time_unit_detected);
    ASSERT_EQ(stream.samples.size(), 2U);
    EXPECT_EQ(stream.samples[1].t_ns, c.step_ns);
  }
}

TEST(CsvImporterTest, DetectsTimeUnitDespiteAnOddInterval) {
  // One long gap among 10 ms steps does not move the median.
  const CsvStream stream = read("0,0,0,0\n10,0,0,0\n20,0,0,0\n5000,0,0,0\n5010,0,0,0\n");
  EXPECT_EQ(stream.report.time_unit, TimeUnit::kMilliseconds);
  EXPECT_DOUBLE_EQ(stream.report.median_rate_hz, 100.0);
}

TEST(CsvImporterTest, UsesGivenTimeUnitWithoutDetecting) {
  // Detection would read steps of 1 as milliseconds; the given unit wins.
  const CsvStream stream = read("0,1,2,3\n1,1,2,3\n2,1,2,3\n", with_unit(TimeUnit::kSeconds));
  EXPECT_FALSE(stream.report.time_unit_detected);
  EXPECT_EQ(stream.report.time_unit, TimeUnit::kSeconds);
  ASSERT_EQ(stream.samples.size(), 3U);
  EXPECT_EQ(stream.samples[2].t_ns, 2'000'000'000);
  EXPECT_DOUBLE_EQ(stream.report.median_rate_hz, 1.0);
}

TEST(CsvImporterTest, RejectsUnrecognisedRateAskingForTimeUnit) {
  for (const char* text : {"0,0,0,0\n0.3,0,0,0\n0.6,0,0,0\n", "0,0,0,0\n300,0,0,0\n600,0,0,0\n",
                           "0,0,0,0\n300000000,0,0,0\n", "0,0,0,0\n1e12,0,0,0\n"}) {
    const ImportError error = read_error(text);
    EXPECT_EQ(error.line(), 0U) << text;
    EXPECT_TRUE(contains(error.reason(), "could not be recognised"));
    EXPECT_TRUE(contains(error.reason(), "pass the time unit"));
  }
}

TEST(CsvImporterTest, RequiresTimeUnitForASingleSample) {
  const ImportError error = read_error("t,x,y,z\n0.5,1,2,3\n");
  EXPECT_EQ(error.line(), 0U);
  EXPECT_TRUE(contains(error.reason(), "time unit"));

  const CsvStream stream = read("t,x,y,z\n0.5,1,2,3\n", with_unit(TimeUnit::kSeconds));
  ASSERT_EQ(stream.samples.size(), 1U);
  EXPECT_EQ(stream.samples[0].t_ns, 500'000'000);
  EXPECT_EQ(stream.report.median_rate_hz, 0.0);
}

TEST(CsvImporterTest, SpreadsReadingsThatShareATimestampBeforeIt) {
  // Navigine's Xiaomi logs stamp bursts of readings with one millisecond. A burst stamped t was
  // delivered at t: its readings are spread back from t, at most the mean interval (4 ms) apart.
  const CsvStream stream = read("0,1,0,0\n0,2,0,0\n0,3,0,0\n10,4,0,0\n10,5,0,0\n20,6,0,0\n");
  EXPECT_EQ(stream.report.time_unit, TimeUnit::kMilliseconds);
  EXPECT_EQ(stream.report.duplicate_timestamps, 0U);
  EXPECT_EQ(stream.report.spread_samples, 3U);
  ASSERT_EQ(stream.samples.size(), 6U);
  const std::vector<std::int64_t> expected_ms = {-8, -4, 0, 6, 10, 20};
  for (std::size_t i = 0; i < expected_ms.size(); ++i) {
    EXPECT_EQ(stream.samples[i].t_ns, expected_ms[i] * 1'000'000) << i;
    EXPECT_EQ(stream.samples[i].value.x(), static_cast<double>(i + 1)) << i;
  }
}

TEST(CsvImporterTest, SpreadsABurstAfterAGapNoWiderThanTheMeanInterval) {
  // Huawei: a burst of 3 stamped 20 ms after a 1 ms rhythm is spread at the mean interval.
  std::string text;
  for (int t = 0; t <= 100; ++t) text += std::to_string(t) + ",0,0,9.8\n";
  for (int i = 0; i < 3; ++i) text += "120," + std::to_string(i) + ",0,9.8\n";
  const CsvStream stream = read(text);
  ASSERT_EQ(stream.samples.size(), 104U);
  const std::int64_t mean_interval_ns = 120'000'000 / 103;
  EXPECT_EQ(stream.samples[101].t_ns, 120'000'000 - 2 * mean_interval_ns);
  EXPECT_EQ(stream.samples[103].t_ns, 120'000'000);
}

TEST(CsvImporterTest, DropsRowsLoggedTwice) {
  const CsvStream stream = read("0,1,0,0\n0,1,0,0\n10,4,0,0\n20,6,0,0\n20,6,0,0\n30,7,0,0\n");
  EXPECT_EQ(stream.report.duplicate_timestamps, 2U);
  EXPECT_EQ(stream.report.spread_samples, 0U);
  ASSERT_EQ(stream.samples.size(), 4U);
  EXPECT_EQ(stream.samples[2].t_ns, 20'000'000);
}

TEST(CsvImporterTest, KeepsOneCopyOfAFileWrittenTwice) {
  // Navigine's NexusShort1.log holds its samples twice: from line 1205 the first lines repeat.
  const std::string once = "0.00,1,0,0\n0.02,2,0,0\n0.04,3,0,0\n0.06,4,0,0\n";
  const CsvStream stream = read("t,x,y,z\n" + once + once);
  EXPECT_EQ(stream.samples.size(), 4U);
  EXPECT_EQ(stream.report.repeated_from_line, 6U);
  EXPECT_EQ(stream.report.repeated_lines, 4U);
  const CsvStream partial = read("t,x,y,z\n" + once + "0.00,1,0,0\n0.02,2,0,0\n");
  EXPECT_EQ(partial.samples.size(), 4U);
  EXPECT_EQ(partial.report.repeated_lines, 2U);
}

TEST(CsvImporterTest, RejectsARepeatThatIsNotVerbatim) {
  const ImportError error =
      read_error("0.00,1,0,0\n0.02,2,0,0\n0.04,3,0,0\n0.00,1,0,0\n0.02,2,0,5\n");
  EXPECT_EQ(error.line(), 5U);
  EXPECT_TRUE(contains(error.reason(), "differs from line 2"));
  EXPECT_TRUE(contains(error.reason(), "from line 4"));
}

TEST(CsvImporterTest, TreatsTimestampsEqualAfterRoundingAsDuplicates) {
  const CsvStream stream =
      read("0.0000000001,1,0,0\n0.0000000002,2,0,0\n", with_unit(TimeUnit::kSeconds));
  ASSERT_EQ(stream.samples.size(), 1U);
  EXPECT_EQ(stream.report.duplicate_timestamps, 1U);
  EXPECT_EQ(stream.samples[0].value.x(), 1.0);
}

TEST(CsvImporterTest, ReportsFileAndLineForMalformedField) {
  std::string text = "t,x,y,z\n";
  for (int i = 10; i < 25; ++i) text += "0." + std::to_string(i) + ",1,2,3\n";
  text += "0.25,1,abc,3\n";  // line 17
  const ImportError error = read_error(text);
  EXPECT_STREQ(error.what(), "data.csv:17: field 3 ('abc') is not a number; expected t,x,y,z");
  EXPECT_EQ(error.file(), "data.csv");
  EXPECT_EQ(error.line(), 17U);
}

TEST(CsvImporterTest, ReportsMalformedTimestamp) {
  const ImportError error = read_error("0.00,1,2,3\n12:00:01,1,2,3\n");
  EXPECT_EQ(error.line(), 2U);
  EXPECT_EQ(error.reason(), "field 1 ('12:00:01') is not a number; expected t,x,y,z");
}

TEST(CsvImporterTest, RejectsEmptyField) {
  const ImportError error = read_error("0.00,1,2,3\n0.01,1,,3\n");
  EXPECT_EQ(error.line(), 2U);
  EXPECT_EQ(error.reason(), "field 3 ('') is not a number; expected t,x,y,z");
}

TEST(CsvImporterTest, RejectsTooFewFields) {
  const ImportError error = read_error("t,x,y,z\n0.00,1,2,3\n0.01,4,5\n");
  EXPECT_EQ(error.line(), 3U);
  EXPECT_EQ(error.reason(), "found 3 fields; expected at least 4 (t,x,y,z)");
}

TEST(CsvImporterTest, RejectsNanAndInfiniteValues) {
  for (const char* bad : {"nan", "NaN", "inf", "-inf", "infinity"}) {
    const ImportError error = read_error("0.00,1,2,3\n0.01,1," + std::string(bad) + ",3\n");
    EXPECT_EQ(error.line(), 2U) << bad;
    EXPECT_EQ(error.reason(),
              "field 3 ('" + std::string(bad) + "') is not a finite number; expected t,x,y,z");
  }
  const ImportError huge = read_error("0.00,1,2,3\n0.01,1e999,2,3\n");
  EXPECT_EQ(huge.reason(), "field 2 ('1e999') is out of range; expected t,x,y,z");
  const ImportError nan_time = read_error("0.00,1,2,3\nnan,1,2,3\n");
  EXPECT_EQ(nan_time.reason(), "field 1 ('nan') is not a finite number; expected t,x,y,z");
}

TEST(CsvImporterTest, RejectsTimestampEarlierThanThePreviousOne) {
  const ImportError error = read_error("t,x,y,z\n0.00,1,2,3\n0.02,1,2,3\n# note\n0.01,1,2,3\n");
  EXPECT_EQ(error.line(), 5U);
  EXPECT_EQ(error.reason(),
            "timestamp '0.01' is earlier than '0.02' on line 3; expected timestamps in "
            "non-decreasing order");
}

TEST(CsvImporterTest, RejectsTimestampsBeyondInt64Nanoseconds) {
  const ImportError digits = read_error("0,1,2,3\n99999999999999999999,1,2,3\n");
  EXPECT_EQ(digits.line(), 2U);
  EXPECT_EQ(digits.reason(), "field 1 ('99999999999999999999') is out of range; expected t,x,y,z");

  const ImportError seconds =
      read_error("0,1,2,3\n9300000000,1,2,3\n", with_unit(TimeUnit::kSeconds));
  EXPECT_EQ(seconds.line(), 2U);
  EXPECT_TRUE(contains(seconds.reason(), "does not fit in 64-bit nanoseconds"));
}

TEST(CsvImporterTest, RejectsEmptyStream) {
  const ImportError error = read_error("");
  EXPECT_STREQ(error.what(),
               "data.csv: no data: the file is empty or holds only blank and comment lines; "
               "expected one t,x,y,z sample per line");
}

TEST(CsvImporterTest, RejectsStreamOfOnlyCommentsAndBlankLines) {
  const ImportError error = read_error("# header comment\n\n   \r\n% more\n");
  EXPECT_EQ(error.line(), 0U);
  EXPECT_TRUE(contains(error.reason(), "no data"));
}

TEST(CsvImporterTest, RejectsHeaderWithoutSamples) {
  const ImportError error = read_error("# exported\nt,x,y,z\n\n");
  EXPECT_EQ(error.line(), 0U);
  EXPECT_EQ(error.reason(), "no samples: only a header (line 2); expected sample lines after it");
}

TEST(CsvImporterTest, EscapesEmbeddedNulInMessages) {
  const ImportError error = read_error("0.00,1,2,3\n0.01,1,2\0,3\n"s);
  EXPECT_EQ(error.line(), 2U);
  EXPECT_EQ(error.reason(), "field 3 ('2\\x00') is not a number; expected t,x,y,z");
}

TEST(CsvImporterTest, RejectsOverlongLine) {
  const std::string text = "0.00,1,2,3\n" + std::string(3 << 20, '1') + "\n";
  const ImportError error = read_error(text);
  EXPECT_EQ(error.line(), 2U);
  EXPECT_TRUE(contains(error.reason(), "line longer than"));
}

TEST(CsvImporterTest, RejectsBinaryFile) {
  std::mt19937 random(7);
  std::string bytes = "\x89PNG\r\n\x1a\n";
  std::uniform_int_distribution<int> byte(0, 255);
  for (int i = 0; i < 4096; ++i) bytes += static_cast<char>(byte(random));
  const ImportError error = read_error(bytes);
  EXPECT_FALSE(error.reason().empty());
}

TEST(CsvImporterTest, NeverFailsOtherThanWithImportErrorOnMutatedFiles) {
  // A valid file with a few bytes replaced, inserted or deleted reaches every stage of the
  // importer; all that may come out is samples in order or an ImportError.
  std::string valid = "t,x,y,z\n";
  for (int i = 0; i < 20; ++i) valid += std::to_string(1000 + 10 * i) + ",0.5,-1.25,9.81\n";
  const std::string alphabet = "0123456789.,;\t \n-+eE#%nai\r";
  std::mt19937 random(2024);
  std::uniform_int_distribution<int> mutations(1, 4);
  std::uniform_int_distribution<int> kind(0, 3);
  std::uniform_int_distribution<std::size_t> pick(0, alphabet.size());  // size() = any byte
  std::uniform_int_distribution<int> any_byte(0, 255);
  int parsed = 0;
  int rejected = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string text = valid;
    for (int m = mutations(random); m > 0 && !text.empty(); --m) {
      const std::size_t at = std::uniform_int_distribution<std::size_t>(0, text.size() - 1)(random);
      const std::size_t index = pick(random);
      const char byte =
          index < alphabet.size() ? alphabet[index] : static_cast<char>(any_byte(random));
      switch (kind(random)) {
        case 0:
          text[at] = byte;
          break;
        case 1:
          text.insert(at, 1, byte);
          break;
        case 2:
          text.erase(at, 1);
          break;
        default:
          text.resize(at);
      }
    }
    try {
      const CsvStream stream = read(text);
      ++parsed;
      ASSERT_FALSE(stream.samples.empty());
      ASSERT_EQ(stream.report.samples, stream.samples.size());
      for (std::size_t i = 1; i < stream.samples.size(); ++i) {
        ASSERT_LT(stream.samples[i - 1].t_ns, stream.samples[i].t_ns) << text;
      }
      for (const core::Sample& sample : stream.samples) ASSERT_TRUE(sample.value.allFinite());
    } catch (const ImportError&) {
      ++rejected;
    }
  }
  EXPECT_GT(parsed, 100);
  EXPECT_GT(rejected, 100);
}

TEST(CsvImporterTest, ReadsFileFromDisk) {
  const std::string path = temp_path("pedonav_csv_importer_read.csv");
  {
    std::ofstream out(path, std::ios::binary);
    out << "t,x,y,z\n0.00,1,2,3\n0.01,4,5,6\n";
  }
  const CsvStream stream = read_file(path, Sensor::kGyroscope);
  std::filesystem::remove(path);
  ASSERT_EQ(stream.samples.size(), 2U);
  EXPECT_EQ(stream.samples[1].t_ns, 10'000'000);
  EXPECT_EQ(stream.samples[1].sensor, Sensor::kGyroscope);
}

TEST(CsvImporterTest, NamesThePathInErrorsFromFiles) {
  const std::string path = temp_path("pedonav_csv_importer_bad.csv");
  {
    std::ofstream out(path, std::ios::binary);
    out << "0.00,1,2,3\n0.01,4,5\n";
  }
  try {
    read_file(path, Sensor::kAccelerometer);
    ADD_FAILURE() << "expected an ImportError";
  } catch (const ImportError& error) {
    EXPECT_EQ(error.file(), path);
    EXPECT_EQ(error.line(), 2U);
  }
  std::filesystem::remove(path);
}

TEST(CsvImporterTest, ReportsWhyAFileCannotBeOpened) {
  const std::string missing = temp_path("pedonav_csv_importer_missing.csv");
  try {
    read_file(missing, Sensor::kAccelerometer);
    ADD_FAILURE() << "expected an ImportError";
  } catch (const ImportError& error) {
    EXPECT_EQ(error.file(), missing);
    EXPECT_EQ(error.line(), 0U);
    EXPECT_EQ(error.reason(), "cannot open: No such file or directory");
  }
  try {
    read_file(::testing::TempDir(), Sensor::kAccelerometer);
    ADD_FAILURE() << "expected an ImportError";
  } catch (const ImportError& error) {
    EXPECT_EQ(error.reason(), "cannot open: Is a directory");
  }
}

TEST(CsvWriterTest, WritesSecondsWithNineDecimalsAndTenSignificantDigits) {
  const std::vector<core::Sample> samples = {
      {1'500'000'001, Sensor::kAccelerometer, Eigen::Vector3d(1.0, -2.5, 1e-5)},
      {1'610'799'669'641'617'701, Sensor::kAccelerometer,
       Eigen::Vector3d(9.80665, 0.1234567890123, -123456.789)}};
  std::ostringstream out;
  write_csv_stream(out, samples);
  EXPECT_EQ(out.str(),
            "t,x,y,z\n"
            "1.500000001,1,-2.5,1e-05\n"
            "1610799669.641617701,9.80665,0.123456789,-123456.789\n");
}

TEST(CsvWriterTest, WritesNegativeTimestamps) {
  const std::vector<core::Sample> samples = {
      {-1'500'000'000, Sensor::kGyroscope, Eigen::Vector3d::Zero()},
      {-1, Sensor::kGyroscope, Eigen::Vector3d::Zero()}};
  std::ostringstream out;
  write_csv_stream(out, samples);
  EXPECT_EQ(out.str(), "t,x,y,z\n-1.500000000,0,0,0\n-0.000000001,0,0,0\n");
}

TEST(CsvWriterTest, WritesOnlyTheHeaderForNoSamples) {
  std::ostringstream out;
  write_csv_stream(out, {});
  EXPECT_EQ(out.str(), "t,x,y,z\n");
}

TEST(CsvWriterTest, RoundTripsThroughTheImporter) {
  std::mt19937 random(11);
  std::uniform_int_distribution<std::int64_t> jitter_ns(-2'000'000, 2'000'000);
  std::normal_distribution<double> value(0.0, 5.0);
  std::vector<core::Sample> samples;
  const std::int64_t start_ns = 1'610'799'669'641'617'701;  // epoch: needs all 19 digits
  for (std::int64_t i = 0; i < 500; ++i) {
    samples.push_back({start_ns + i * 20'000'000 + jitter_ns(random), Sensor::kGyroscope,
                       Eigen::Vector3d(value(random), value(random) * 1e-6, value(random) * 1e6)});
  }
  std::ostringstream out;
  write_csv_stream(out, samples);
  const std::string text = out.str();
  const CsvStream stream = read_csv({text, "round.csv"}, Sensor::kGyroscope, {});
  EXPECT_EQ(stream.report.time_unit, TimeUnit::kSeconds);
  EXPECT_NEAR(stream.report.median_rate_hz, 50.0, 5.0);
  ASSERT_EQ(stream.samples.size(), samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) {
    ASSERT_EQ(stream.samples[i].t_ns, samples[i].t_ns) << i;
    for (Eigen::Index axis = 0; axis < 3; ++axis) {
      const double expected = samples[i].value[axis];
      ASSERT_NEAR(stream.samples[i].value[axis], expected, 1e-9 * std::abs(expected)) << i;
    }
  }
}

}  // namespace
}  // namespace pedonav::formats

#include "formats/importers.h"

#include <gtest/gtest.h>

#include <string>

#include "formats/import_error.h"
#include "tests/formats/test_files.h"

namespace pedonav::formats {
namespace {

using testing::contains;

TEST(ImportersTest, NamesEveryFormat) {
  for (const Format format :
       {Format::kCsv, Format::kIlc, Format::kIpin, Format::kSensorLogger, Format::kPhyphox}) {
    EXPECT_EQ(parse_format(format_name(format)), format);
  }
  EXPECT_FALSE(parse_format("auto").has_value());
}

TEST(ImportersTest, DetectsEachFormatFromItsContent) {
  const auto dir = testing::test_dir();
  EXPECT_EQ(
      detect_format(testing::write_file(
          dir / "path.txt", "#\tstartTime:1\n1574570929727\tTYPE_ACCELEROMETER\t0\t0\t9.8\t2\n")),
      Format::kIlc);
  EXPECT_EQ(detect_format(testing::write_file(dir / "log.txt",
                                              "% GetSensorData\nACCE;0.05;1.05;0;0;9.8;3\n")),
            Format::kIpin);
  EXPECT_EQ(detect_format(
                testing::write_file(dir / "raw.csv", "\"Time (s)\",\"Acceleration x (m/s^2)\"\n")),
            Format::kPhyphox);
  EXPECT_EQ(detect_format(
                testing::write_file(dir / "navigine.log", "33 0.9\n1533316797050 -0.9 1.6 8.8\n")),
            Format::kCsv);
  testing::write_file(dir / "sl" / "Accelerometer.csv", "time,seconds_elapsed,z,y,x\n");
  EXPECT_EQ(detect_format((dir / "sl").string()), Format::kSensorLogger);
  const std::string zip = testing::write_zip(
      dir / "phyphox.zip", {{"Accelerometer.csv", "\"Time (s)\",\"Acceleration x (m/s^2)\"\n"}});
  EXPECT_EQ(detect_format(zip), Format::kPhyphox);
}

TEST(ImportersTest, SaysWhenItCannotTell) {
  const auto dir = testing::test_dir();
  try {
    detect_format(testing::write_file(dir / "notes.txt", "hello\nworld\n"));
    FAIL() << "expected an ImportError";
  } catch (const ImportError& error) {
    EXPECT_TRUE(contains(error.reason(), "cannot detect the format"));
  }
  testing::write_file(dir / "empty" / "readme.txt", "x");
  EXPECT_THROW(detect_format((dir / "empty").string()), ImportError);
  EXPECT_THROW(detect_format((dir / "missing").string()), ImportError);
}

TEST(ImportersTest, CsvRecordingMergesBothFilesAndDropsLeadingZeroSamples) {
  const auto dir = testing::test_dir();
  ImportRequest request;
  request.accelerometer = testing::write_file(
      dir / "acc.csv", "t,x,y,z\n0.00,0,0,0\n0.02,0,0,9.8\n0.04,0,0,9.8\n0.06,0,0,9.8\n");
  request.gyroscope = testing::write_file(dir / "gyro.csv", "0.02,1,2,3\n0.03,1,2,3\n0.05,1,2,3\n");
  const Recording recording = import_recording(request);
  ASSERT_EQ(recording.samples.size(), 6U);
  EXPECT_EQ(recording.samples[0].t_ns, 20'000'000);
  EXPECT_EQ(recording.samples[0].sensor, core::Sensor::kAccelerometer) << "ties: sensor order";
  EXPECT_EQ(recording.samples[1].sensor, core::Sensor::kGyroscope);
  EXPECT_EQ(recording.samples[2].t_ns, 30'000'000);
  EXPECT_EQ(recording.report.first_t_ns, 20'000'000);
  EXPECT_EQ(recording.report.last_t_ns, 60'000'000);
  ASSERT_EQ(recording.report.notes.size(), 1U);
  EXPECT_TRUE(contains(recording.report.notes[0], "1 leading all-zero sample(s) dropped"));
  EXPECT_TRUE(contains(recording.report.streams[0].units, "time in s (detected)"));
}

TEST(ImportersTest, TimestampsBeyondTwoToTheSixtySecondAreRefusedWithTheFile) {
  const auto dir = testing::test_dir();
  ImportRequest request;
  request.accelerometer_options.time_unit = TimeUnit::kNanoseconds;
  request.accelerometer = testing::write_file(
      dir / "acc.csv", "-6100000000000000000,0,0,9.8\n6100000000000000000,0,0,9.8\n");
  try {
    import_recording(request);
    FAIL() << "expected an ImportError";
  } catch (const ImportError& error) {
    EXPECT_TRUE(contains(error.what(), "acc.csv")) << error.what();
    EXPECT_TRUE(contains(error.what(), "beyond ±2^62 ns")) << error.what();
  }
}

TEST(ImportersTest, CsvRecordingReportsAFileWrittenTwice) {
  const auto dir = testing::test_dir();
  const std::string once = "1000 0 0 9.8\n1020 0 0 9.7\n1040 0 0 9.9\n";
  ImportRequest request;
  request.accelerometer = testing::write_file(dir / "twice.log", "3 0.9\n" + once + once);
  request.accelerometer_options.skip_lines = 1;
  const Recording recording = import_recording(request);
  EXPECT_EQ(recording.samples.size(), 3U);
  ASSERT_EQ(recording.report.notes.size(), 1U);
  EXPECT_TRUE(
      contains(recording.report.notes[0], "repeats its first samples verbatim from line 5"));
}

TEST(ImportersTest, RejectsAnAccelerometerThatIsAllZero) {
  const auto dir = testing::test_dir();
  ImportRequest request;
  request.accelerometer = testing::write_file(dir / "zero.csv", "0.00,0,0,0\n0.02,0,0,0\n");
  EXPECT_THROW(import_recording(request), ImportError);
}

// The byte-level import reads the same as the path-based one, and errors carry the Source's name
// (in the service, the upload's part) instead of a path.
TEST(ImportersTest, BytesImportAsTheirFileDoesAndErrorsCarryTheirName) {
  const auto dir = testing::test_dir();
  const std::string accel = "t,x,y,z\n0.00,0,0,9.8\n0.02,0,0,9.7\n0.04,0,0,9.9\n";
  const std::string ilc = "#\tstartTime:1\n1574570929727\tTYPE_ACCELEROMETER\t0\t0\t9.8\t2\n" +
                          std::string("1574570929747\tTYPE_ACCELEROMETER\t0\t0\t9.7\t2\n");
  ImportRequest paths;
  paths.accelerometer = testing::write_file(dir / "acc.csv", accel);
  SourceRequest bytes;
  bytes.accelerometer = {accel, "accelerometer"};
  const Recording from_bytes = import_recording(bytes);
  const Recording from_file = import_recording(paths);
  ASSERT_EQ(from_bytes.samples.size(), 3U);
  ASSERT_EQ(from_file.samples.size(), 3U);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(from_bytes.samples[i].t_ns, from_file.samples[i].t_ns);
    EXPECT_EQ(from_bytes.samples[i].value, from_file.samples[i].value);
  }
  EXPECT_EQ(from_bytes.report.streams[0].source, "accelerometer");
  EXPECT_EQ(from_file.report.streams[0].source, paths.accelerometer);

  EXPECT_EQ(detect_format(Source{ilc, "recording"}), Format::kIlc);
  const std::string zip =
      testing::zip_archive({{"Accelerometer.csv", "\"Time (s)\",\"Acceleration x (m/s^2)\"\n"}});
  EXPECT_EQ(detect_format(Source{zip, "recording"}), Format::kPhyphox);
  SourceRequest log;
  log.format = Format::kIlc;
  log.input = {ilc, "recording"};
  EXPECT_EQ(import_recording(log).samples.size(), 2U);

  bytes.accelerometer = {"t,x,y,z\n0.00,0,0,9.8\n0.02,0,oops,9.8\n", "accelerometer"};
  try {
    import_recording(bytes);
    FAIL() << "expected an ImportError";
  } catch (const ImportError& error) {
    EXPECT_TRUE(contains(error.what(), "accelerometer:3: ")) << error.what();
  }
  try {
    detect_format(Source{"hello\nworld\n", "recording"});
    FAIL() << "expected an ImportError";
  } catch (const ImportError& error) {
    EXPECT_TRUE(contains(error.what(), "recording: cannot detect the format")) << error.what();
  }
  log.format = Format::kSensorLogger;  // not a ZIP
  EXPECT_THROW(import_recording(log), ImportError);
}

}  // namespace
}  // namespace pedonav::formats

#include "formats/ilc_importer.h"

#include <gtest/gtest.h>

#include <string>

#include "formats/import_error.h"
#include "formats/importers.h"
#include "tests/formats/test_files.h"

namespace pedonav::formats {
namespace {

using testing::contains;

// A path file as the Indoor Location Competition wrote them, shortened.
std::string path_file() {
  return "#\tstartTime:1574570929589\n"
         "#\tSiteID:5dd3\tSiteName:x\tFloorId:5dd3\tFloorName:B1\n"
         "#\tBrand:OPPO\tModel:PBCM10\tAndroidName:8.1.0\tAPILevel:27\t\n"
         "1574570929595\tTYPE_DIST1\t18.2\t4.1\t2.1\n"
         "1574570929600\tTYPE_WAYPOINT\t190.29123\t196.78946\n"
         "1574570929727\tTYPE_ACCELEROMETER\t-0.84\t0.65\t9.52\t2\n"
         "1574570929727\tTYPE_MAGNETIC_FIELD\t-29.8\t-13.7\t-28.0\t3\n"
         "1574570929727\tTYPE_GYROSCOPE\t0.41\t-0.07\t0.03\t3\n"
         "1574570929727\tTYPE_ACCELEROMETER_UNCALIBRATED\t-0.7\t0.6\t9.6\t0.0\t0.0\t0.0\t3\n"
         "1574570929747\tTYPE_ACCELEROMETER\t-0.62\t0.70\t9.27\t2\n"
         "1574570929747\tTYPE_GYROSCOPE\t0.36\t-0.18\t0.02\t3\n"
         "1574570931545\tTYPE_WIFI\t\t24:da:33:7b:3f:bd\t-50\t2437\t1574570929941\n"
         "1574570929767\tTYPE_ACCELEROMETER\t-0.45\t0.65\t9.02\t2\n"
         "1574570929767\tTYPE_GYROSCOPE\t0.30\t-0.10\t0.01\t3\n"
         "1574570929760\tTYPE_WAYPOINT\t198.69931\t195.51688\n"
         "#\tendTime:1574570975701\n";
}

Recording read(const std::string& text) { return read_ilc({text, "path.txt"}); }

ImportError read_error(const std::string& text) {
  try {
    read(text);
  } catch (const ImportError& error) {
    return error;
  }
  ADD_FAILURE() << "expected an ImportError";
  return {"", 0, ""};
}

TEST(IlcImporterTest, ReadsTheCalibratedStreamsInTimeOrder) {
  const Recording recording = read(path_file());
  EXPECT_EQ(recording.report.format, "ilc");
  ASSERT_EQ(recording.samples.size(), 7U);
  // Ties in time keep sensor order: accelerometer, gyroscope, magnetometer.
  EXPECT_EQ(recording.samples[0].sensor, core::Sensor::kAccelerometer);
  EXPECT_EQ(recording.samples[1].sensor, core::Sensor::kGyroscope);
  EXPECT_EQ(recording.samples[2].sensor, core::Sensor::kMagnetometer);
  EXPECT_EQ(recording.samples[0].t_ns, 1'574'570'929'727'000'000);
  EXPECT_EQ(recording.samples[0].value, Eigen::Vector3d(-0.84, 0.65, 9.52));
  EXPECT_EQ(recording.samples.back().t_ns, 1'574'570'929'767'000'000);
  ASSERT_EQ(recording.report.streams.size(), 3U);
  EXPECT_EQ(recording.report.streams[0].samples, 3U);
  EXPECT_DOUBLE_EQ(recording.report.streams[0].median_rate_hz, 50.0);
  EXPECT_TRUE(recording.has(core::Sensor::kGyroscope));
}

TEST(IlcImporterTest, ReadsWaypointsAsReferencePositionsInTimeOrder) {
  const Recording recording = read(path_file());
  ASSERT_EQ(recording.reference.size(), 2U);
  EXPECT_EQ(recording.reference[0].t_ns, 1'574'570'929'600'000'000);
  EXPECT_EQ(recording.reference[0].position_m, Eigen::Vector2d(190.29123, 196.78946));
  EXPECT_EQ(recording.reference[1].t_ns, 1'574'570'929'760'000'000);
  EXPECT_FALSE(recording.reference[0].latitude_deg.has_value());
  EXPECT_EQ(recording.report.reference_positions, 2U);
}

TEST(IlcImporterTest, ReportsDeviceAndSkippedRecords) {
  const Recording recording = read(path_file());
  const std::vector<std::string>& notes = recording.report.notes;
  ASSERT_GE(notes.size(), 2U);
  EXPECT_EQ(notes[0], "device: OPPO PBCM10 (Android 8.1.0)");
  EXPECT_TRUE(contains(notes[1], "TYPE_ACCELEROMETER_UNCALIBRATED 1"));
  EXPECT_TRUE(contains(notes[1], "TYPE_WIFI 1"));
}

TEST(IlcImporterTest, RejectsMalformedRecordsWithTheLine) {
  ImportError error = read_error(path_file() + "1574570929787\tTYPE_GYROSCOPE\t0.3\tx\t0.1\t3\n");
  EXPECT_EQ(error.line(), 17U);
  EXPECT_EQ(error.reason(), "field 4 ('x') is not a number; expected unix_ms, TYPE, x, y, z");
  error = read_error(path_file() + "1574570929787\tTYPE_WAYPOINT\t1.0\n");
  EXPECT_EQ(error.reason(), "found 3 fields; expected unix_ms, TYPE_WAYPOINT, x_m, y_m");
  error = read_error(path_file() + "12:00\tTYPE_ACCELEROMETER\t0\t0\t9.8\n");
  EXPECT_TRUE(contains(error.reason(), "expected Unix time in integer milliseconds"));
  error = read_error(path_file() + "garbage line\n");
  EXPECT_TRUE(contains(error.reason(), "expected a record 'unix_ms<TAB>TYPE_...'"));
}

TEST(IlcImporterTest, RejectsASensorGoingBackInTime) {
  const ImportError error =
      read_error(path_file() + "1574570929700\tTYPE_ACCELEROMETER\t0\t0\t9.8\t2\n");
  EXPECT_EQ(error.line(), 17U);
  EXPECT_TRUE(contains(error.reason(), "TYPE_ACCELEROMETER timestamp 1574570929.7 s is earlier"));
  EXPECT_TRUE(contains(error.reason(), "on line 13"));
}

TEST(IlcImporterTest, RejectsAFileWithoutAccelerometer) {
  const ImportError error = read_error("#\tstartTime:1\n1\tTYPE_WIFI\tx\n");
  EXPECT_EQ(error.line(), 0U);
  EXPECT_TRUE(contains(error.reason(), "no TYPE_ACCELEROMETER records"));
  EXPECT_TRUE(contains(read_error("").reason(), "no TYPE_ACCELEROMETER records"));
}

TEST(IlcImporterTest, ReadsFromAFileAndNamesAMissingOne) {
  const auto dir = testing::test_dir();
  const std::string path = testing::write_file(dir / "path.txt", path_file());
  const auto read_file = [](const std::string& file) {
    ImportRequest request;
    request.format = Format::kIlc;
    request.input = file;
    return import_recording(request);
  };
  EXPECT_EQ(read_file(path).samples.size(), 7U);
  EXPECT_THROW(read_file((dir / "missing.txt").string()), ImportError);
}

}  // namespace
}  // namespace pedonav::formats

#include "formats/ipin_importer.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "formats/import_error.h"
#include "formats/local_frame.h"
#include "tests/formats/test_files.h"

namespace pedonav::formats {
namespace {

using testing::contains;

constexpr std::int64_t kMs = 1'000'000;

// A GetSensorData log at 50 Hz: the sensor clock is 1000 s ahead of the app clock, and the app
// stamps each record 1-9 ms after the sensor (median 4 ms).
std::string log_file() {
  std::string text =
      "% LogFile created by the 'GetSensorData' App for Android.\n"
      "% Manufacturer:            \tsamsung\n"
      "% Model:                   \tSM-A520F\n"
      "%\n"
      "\n";
  const int delay_ms[] = {3, 9, 1, 4, 2, 8, 5, 2};
  char times[64];
  for (int i = 0; i < 8; ++i) {
    std::snprintf(times, sizeof times, "%.4f;%.4f", i * 0.02 + delay_ms[i] / 1000.0,
                  1000.0 + i * 0.02);
    text += "ACCE;" + std::string(times) + ";0.1;0.2;9.8;3\n";
    text += "GYRO;" + std::string(times) + ";0.01;0.02;0.03;3\n";
    if (i == 2) text += "WIFI;0.05;1000.05;eduroam;00:11:22:33:44:55;2412;-60\n";
  }
  text += "POSI;0.0500;1;49.461316433032;11.110964442580;0;100\n";
  text += "POSI;0.1500;2;49.461406433032;11.110964442580;0;100\n";
  return text;  // 24 lines
}

Recording read(const std::string& text) { return read_ipin({text, "log.txt"}); }

ImportError read_error(const std::string& text) {
  try {
    read(text);
  } catch (const ImportError& error) {
    return error;
  }
  ADD_FAILURE() << "expected an ImportError";
  return {"", 0, ""};
}

TEST(IpinImporterTest, KeepsSensorIntervalsOnTheAppClock) {
  const Recording recording = read(log_file());
  ASSERT_EQ(recording.report.streams.size(), 2U);
  EXPECT_EQ(recording.report.streams[0].samples, 8U);
  // Exactly 20 ms apart (the sensor clock), shifted onto the app clock by the median offset.
  std::vector<std::int64_t> accel_t_ns;
  for (const core::Sample& sample : recording.samples) {
    if (sample.sensor == core::Sensor::kAccelerometer) accel_t_ns.push_back(sample.t_ns);
  }
  ASSERT_EQ(accel_t_ns.size(), 8U);
  for (std::size_t i = 1; i < accel_t_ns.size(); ++i) {
    EXPECT_EQ(accel_t_ns[i] - accel_t_ns[i - 1], 20 * kMs);
  }
  EXPECT_EQ(accel_t_ns[0], 4 * kMs);
  EXPECT_TRUE(contains(recording.report.notes[1], "moved onto the app clock"));
  EXPECT_EQ(recording.report.notes[0], "device: samsung SM-A520F");
  EXPECT_TRUE(contains(recording.report.notes[2], "WIFI 1"));
}

TEST(IpinImporterTest, FallsBackToAppTimeWhenSensorTimeGoesBack) {
  std::string text = log_file();
  text += "ACCE;0.2000;999.0;0.1;0.2;9.8;3\n";
  const Recording recording = read(text);
  EXPECT_TRUE(contains(recording.report.notes[1], "app timestamps for all sensors"));
  EXPECT_EQ(recording.samples.back().t_ns, 200 * kMs);
}

TEST(IpinImporterTest, ReadsLandmarksAsEastNorthAroundTheFirst) {
  const Recording recording = read(log_file());
  ASSERT_EQ(recording.reference.size(), 2U);
  EXPECT_EQ(recording.reference[0].t_ns, 50 * kMs);
  EXPECT_EQ(recording.reference[0].position_m, Eigen::Vector2d::Zero());
  EXPECT_NEAR(recording.reference[1].position_m.y(), 10.0, 0.05);  // 0.00009° of latitude
  EXPECT_NEAR(recording.reference[1].position_m.x(), 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(*recording.reference[1].latitude_deg, 49.461406433032);
  EXPECT_DOUBLE_EQ(*recording.reference[1].longitude_deg, 11.110964442580);
}

TEST(IpinImporterTest, RejectsMalformedRecordsWithTheLine) {
  ImportError error = read_error(log_file() + "GYRO;0.3;1000.3;0.1;abc;0.3;3\n");
  EXPECT_EQ(error.line(), 25U);
  EXPECT_EQ(error.reason(),
            "field 5 ('abc') is not a number; expected GYRO;app_s;sensor_s;x;y;z;accuracy");
  error = read_error(log_file() + "POSI;0.3;3;91.0;11.0;0;100\n");
  EXPECT_TRUE(contains(error.reason(), "expected degrees within"));
  error = read_error(log_file() + "ACCE;0.3;1000.3\n");
  EXPECT_TRUE(contains(error.reason(), "found 3 fields"));
  for (const char* line : {"just text\n", "acce;1;2;3\n",
                           "\x7f"
                           "ELF;x\n"}) {
    error = read_error(log_file() + line);
    EXPECT_EQ(error.line(), 25U) << line;
    EXPECT_TRUE(contains(error.reason(), "expected a record 'TAG;app_s;...'")) << line;
  }
}

TEST(IpinImporterTest, RejectsAppTimeGoingBack) {
  const ImportError error = read_error(log_file() + "ACCE;0.0100;1000.5;0.1;0.2;9.8;3\n");
  EXPECT_EQ(error.line(), 25U);
  EXPECT_TRUE(contains(error.reason(), "ACCE app timestamp 0.0100 s is earlier than"));
}

TEST(IpinImporterTest, RejectsALogWithoutAccelerometer) {
  EXPECT_TRUE(contains(read_error("% header\nPOSI;1;1;49;11;0;0\n").reason(), "no ACCE records"));
}

}  // namespace
}  // namespace pedonav::formats

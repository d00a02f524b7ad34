#include "formats/sensorlogger_importer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "formats/import_error.h"
#include "formats/importers.h"
#include "tests/formats/test_files.h"

namespace pedonav::formats {
namespace {

using testing::contains;
namespace fs = std::filesystem;

constexpr std::int64_t kStartNs = 1'610'458'369'552'987'400;  // epoch ns, as the app writes
constexpr std::int64_t kStepNs = 10'000'000;                  // 100 Hz
constexpr int kRows = 400;                                    // 2 s at rest, then 2 s moving

// A Sensor Logger CSV: `time,seconds_elapsed,z,y,x` with the axes of value(i) written z, y, x.
std::string sensor_csv(const std::function<Eigen::Vector3d(int)>& value) {
  std::string text = "time,seconds_elapsed,z,y,x\n";
  for (int i = 0; i < kRows; ++i) {
    const Eigen::Vector3d v = value(i);
    char line[160];
    std::snprintf(line, sizeof line, "%lld,%.2f,%.9g,%.9g,%.9g\n",
                  static_cast<long long>(kStartNs + i * kStepNs), i * 0.01, v.z(), v.y(), v.x());
    text += line;
  }
  return text;
}

// The user's acceleration (gravity removed): zero at rest, a vertical bounce after 2 s.
Eigen::Vector3d user_acceleration(int i, double scale) {
  const double bounce = i < 200 ? 0.0 : 2.0 * std::sin(i * 0.12);
  return scale * Eigen::Vector3d(0.1 * bounce, 0.2 * bounce, bounce);
}

// An iPhone lying face up: iOS reports gravity as (0, 0, -1 g) and acceleration with iOS signs.
struct Export {
  double scale = 1.0;  // 1 for m/s², 1 / 9.80665 for g
  bool orientation = true;
  bool gravity = true;
  Eigen::Vector3d gravity_ios = {0.0, 0.0, -9.80665};
  std::string platform = "ios";
};

std::vector<std::pair<std::string, std::string>> members(const Export& e) {
  std::vector<std::pair<std::string, std::string>> files = {
      {"Accelerometer.csv",
       sensor_csv([&](int i) -> Eigen::Vector3d { return user_acceleration(i, e.scale); })},
      {"Gyroscope.csv", sensor_csv([](int i) -> Eigen::Vector3d {
         return {0.01 * i, 0.02, -0.03};
       })},
      {"Metadata.csv",
       "version,device name,recording time,platform\n2,iPhone,2021-00-12," + e.platform + "\n"}};
  if (e.gravity) {
    files.push_back({"Gravity.csv",
                     sensor_csv([&](int) -> Eigen::Vector3d { return e.scale * e.gravity_ios; })});
  }
  if (e.orientation) {
    std::string text = "time,yaw,qx,qz,roll,qw,qy,pitch\n";
    for (int i = 0; i < kRows; i += 50) {
      text += std::to_string(kStartNs + i * kStepNs) + ",0,0,0,0,1,0,0\n";
    }
    files.push_back({"Orientation.csv", text});
  }
  return files;
}

std::string write_folder(const fs::path& dir, const Export& e) {
  for (const auto& [name, content] : members(e)) testing::write_file(dir / name, content);
  return dir.string();
}

Recording read_folder(const std::string& path) {
  return read_sensorlogger(ExportFiles::folder(path));
}

bool any_note(const Recording& recording, const std::string& part) {
  for (const std::string& note : recording.report.notes) {
    if (note.find(part) != std::string::npos) return true;
  }
  return false;
}

std::vector<core::Sample> of(const Recording& recording, core::Sensor sensor) {
  std::vector<core::Sample> samples;
  for (const core::Sample& sample : recording.samples) {
    if (sample.sensor == sensor) samples.push_back(sample);
  }
  return samples;
}

void expect_android_face_up(const Recording& recording) {
  const std::vector<core::Sample> accel = of(recording, core::Sensor::kAccelerometer);
  ASSERT_EQ(accel.size(), static_cast<std::size_t>(kRows));
  EXPECT_EQ(accel[0].t_ns, kStartNs);
  EXPECT_NEAR(accel[0].value.z(), 9.80665, 1e-6);  // Android: +g on z lying face up
  const Eigen::Vector3d expected =
      -(user_acceleration(300, 1.0) + Eigen::Vector3d(0.0, 0.0, -9.80665));
  EXPECT_NEAR((accel[300].value - expected).norm(), 0.0, 1e-6);
}

TEST(SensorLoggerImporterTest, AddsGravityBackAndDetectsTheIosSignFromOrientation) {
  const Recording recording = read_folder(write_folder(testing::test_dir(), {}));
  EXPECT_EQ(recording.report.format, "sensorlogger");
  expect_android_face_up(recording);
  EXPECT_TRUE(any_note(recording, "gravity added back from"));
  EXPECT_TRUE(any_note(recording, "iOS sign convention detected: accelerometer negated"));
  EXPECT_TRUE(any_note(recording, "device: iPhone (ios)"));
  const std::vector<core::Sample> gyro = of(recording, core::Sensor::kGyroscope);
  ASSERT_EQ(gyro.size(), static_cast<std::size_t>(kRows));
  EXPECT_NEAR((gyro[100].value - Eigen::Vector3d(1.0, 0.02, -0.03)).norm(), 0.0, 1e-9)
      << "z,y,x columns mapped by name; gyroscope signs kept";
}

TEST(SensorLoggerImporterTest, ReadsAZipOfTheExportFolder) {
  const auto dir = testing::test_dir();
  std::vector<std::pair<std::string, std::string>> wrapped;
  for (auto [name, content] : members({})) wrapped.push_back({"walk/" + name, content});
  const std::string zip = (dir / "walk.zip").string();
  const std::string bytes = testing::zip_archive(wrapped);
  const Recording recording = read_sensorlogger(ExportFiles(Source{bytes, zip}));
  expect_android_face_up(recording);
  EXPECT_EQ(recording.report.streams[0].source, zip + ":walk/Accelerometer.csv");
}

TEST(SensorLoggerImporterTest, ConvertsExportsInG) {
  Export e;
  e.scale = 1.0 / 9.80665;
  const Recording recording = read_folder(write_folder(testing::test_dir(), e));
  expect_android_face_up(recording);
  EXPECT_TRUE(any_note(recording, "units g"));
  EXPECT_TRUE(contains(recording.report.streams[0].units, "converted from g"));
}

TEST(SensorLoggerImporterTest, WithoutOrientationAFaceUpRestGivesTheSign) {
  Export e;
  e.orientation = false;
  e.platform = "android";  // the data, not the platform, decides
  const Recording recording = read_folder(write_folder(testing::test_dir(), e));
  expect_android_face_up(recording);
  EXPECT_TRUE(any_note(recording, "gravity on z at rest, taken as screen up"));
}

TEST(SensorLoggerImporterTest, KeepsAndroidSignsAndTotalAcceleration) {
  const auto dir = testing::test_dir();
  Export e;
  e.gravity = false;
  write_folder(dir, e);
  fs::remove(dir / "Accelerometer.csv");
  testing::write_file(dir / "TotalAcceleration.csv", sensor_csv([](int i) -> Eigen::Vector3d {
                        return -(user_acceleration(i, 1.0) + Eigen::Vector3d(0.0, 0.0, -9.80665));
                      }));
  const Recording recording = read_folder(dir.string());
  expect_android_face_up(recording);
  EXPECT_TRUE(any_note(recording, "Android sign convention detected"));
  EXPECT_TRUE(any_note(recording, "units: m/s²"));
}

TEST(SensorLoggerImporterTest, FallsBackToThePlatformWhenNothingElseTells) {
  Export e;
  e.orientation = false;
  e.gravity_ios = {0.0, -9.80665, 0.0};  // upright: gravity on y
  const Recording recording = read_folder(write_folder(testing::test_dir(), e));
  const std::vector<core::Sample> accel = of(recording, core::Sensor::kAccelerometer);
  EXPECT_NEAR(accel[0].value.y(), 9.80665, 1e-6);
  EXPECT_TRUE(any_note(recording, "iOS sign convention assumed from platform 'ios'"));
}

// The export at path as the command line reads it (a folder, or a file that must be a ZIP).
ImportError import_error(const std::string& path) {
  try {
    ImportRequest request;
    request.format = Format::kSensorLogger;
    request.input = path;
    import_recording(request);
  } catch (const ImportError& error) {
    return error;
  }
  ADD_FAILURE() << "expected an ImportError";
  return {"", 0, ""};
}

TEST(SensorLoggerImporterTest, RejectsWhatItCannotReadWithFileAndLine) {
  const auto dir = testing::test_dir();
  write_folder(dir, {});
  const std::string accel = (dir / "Accelerometer.csv").string();

  testing::write_file(accel, "time,z,y\n1,2,3\n");
  ImportError error = import_error(dir.string());
  EXPECT_EQ(error.file(), accel);
  EXPECT_EQ(error.line(), 1U);
  EXPECT_TRUE(contains(error.reason(), "has no column 'x'"));

  testing::write_file(accel, "time,z,y,x\n1,2,3,4\n2,2,abc,4\n");
  error = import_error(dir.string());
  EXPECT_EQ(error.line(), 3U);
  EXPECT_EQ(error.reason(), "column 'y' ('abc') is not a number");

  testing::write_file(accel, "time,z,y,x\n5,2,3,4\n4,2,3,4\n");
  EXPECT_EQ(import_error(dir.string()).line(), 3U);

  testing::write_file(accel, "time,z,y,x\n1.5,2,3,4\n");
  EXPECT_TRUE(contains(import_error(dir.string()).reason(), "expected epoch nanoseconds"));

  write_folder(dir, {});
  fs::remove(dir / "Gravity.csv");
  EXPECT_TRUE(contains(import_error(dir.string()).reason(), "cannot tell the units"));

  fs::remove(dir / "Accelerometer.csv");
  EXPECT_TRUE(contains(import_error(dir.string()).reason(), "not found"));

  EXPECT_TRUE(contains(import_error((dir / "nothing").string()).reason(), "cannot open"));
}

}  // namespace
}  // namespace pedonav::formats

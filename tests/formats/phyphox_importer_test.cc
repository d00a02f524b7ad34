#include "formats/phyphox_importer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "core/pipeline.h"
#include "core/simulator.h"
#include "formats/import_error.h"
#include "formats/importers.h"
#include "tests/formats/test_files.h"

namespace pedonav::formats {
namespace {

using testing::contains;

constexpr std::int64_t kMs = 1'000'000;

// phyphox's "0.000000000E0" format with the given decimal separator.
std::string e_notation(double value, char decimal) {
  char text[32];
  std::snprintf(text, sizeof text, "%.9E", value);
  std::string out = text;  // "1.234567890E+01": phyphox writes E1, E-2
  const std::size_t e = out.find('E');
  int exponent = std::stoi(out.substr(e + 1));
  out = out.substr(0, e) + "E" + std::to_string(exponent);
  for (char& c : out) c = c == '.' ? decimal : c;
  return out;
}

std::vector<core::Sample> of(const Recording& recording, core::Sensor sensor) {
  std::vector<core::Sample> samples;
  for (const core::Sample& sample : recording.samples) {
    if (sample.sensor == sensor) samples.push_back(sample);
  }
  return samples;
}

// "Acceleration with g" as phyphox exports it, at 50 Hz.
std::string acceleration_csv(char separator, char decimal, int rows = 50) {
  const std::string s(1, separator);
  std::string text = "\"Time (s)\"" + s + "\"Acceleration x (m/s^2)\"" + s +
                     "\"Acceleration y (m/s^2)\"" + s + "\"Acceleration z (m/s^2)\"" + s +
                     "\"Absolute acceleration (m/s^2)\"\n";
  for (int i = 0; i < rows; ++i) {
    text += e_notation(i * 0.02, decimal) + s + e_notation(0.01 * i, decimal) + s +
            e_notation(-0.5, decimal) + s + e_notation(9.81, decimal) + s +
            e_notation(9.8, decimal) + "\n";
  }
  return text;
}

TEST(PhyphoxImporterTest, ReadsEveryCsvDialect) {
  const std::vector<std::pair<char, char>> dialects = {
      {',', '.'}, {'\t', '.'}, {';', ','}, {'\t', ','}};
  for (const auto& [separator, decimal] : dialects) {
    const std::string text = acceleration_csv(separator, decimal);
    const Recording recording = read_phyphox(Source{text, "Raw Data.csv"});
    const std::vector<core::Sample> accel = of(recording, core::Sensor::kAccelerometer);
    ASSERT_EQ(accel.size(), 50U) << separator << decimal;
    EXPECT_EQ(accel[10].t_ns, 200 * kMs);
    EXPECT_NEAR((accel[10].value - Eigen::Vector3d(0.1, -0.5, 9.81)).norm(), 0.0, 1e-9);
    EXPECT_EQ(recording.report.format, "phyphox");
  }
}

// The same export saved again without quotes (a spreadsheet does that) is still phyphox, in each
// dialect, and auto-detection sends it to this importer rather than to the generic CSV reader.
TEST(PhyphoxImporterTest, ReadsHeadersWithoutQuotes) {
  for (const auto& [separator, decimal] :
       std::vector<std::pair<char, char>>{{',', '.'}, {'\t', '.'}, {';', ','}}) {
    std::string text = acceleration_csv(separator, decimal);
    std::erase(text, '"');
    const Source source{text, "Raw Data.csv"};
    ASSERT_EQ(detect_format(source), Format::kPhyphox) << separator << decimal;
    const Recording recording = read_phyphox(source);
    const std::vector<core::Sample> accel = of(recording, core::Sensor::kAccelerometer);
    ASSERT_EQ(accel.size(), 50U) << separator << decimal;
    EXPECT_EQ(accel[10].t_ns, 200 * kMs);
    EXPECT_NEAR((accel[10].value - Eigen::Vector3d(0.1, -0.5, 9.81)).norm(), 0.0, 1e-9);
  }
  EXPECT_FALSE(phyphox_delimiter("time,seconds_elapsed,z,y,x"));  // Sensor Logger
  EXPECT_FALSE(phyphox_delimiter("t_ns,x,y,z"));                  // pedonav's own CSV
  EXPECT_EQ(phyphox_delimiter("Time (s)\tAcceleration x (m/s^2)"), '\t');
}

TEST(PhyphoxImporterTest, ReadsSeveralSensorsEachWithItsTimeColumnAndNaNPadding) {
  std::string text =
      "\"Time (s)\",\"Acceleration x (m/s^2)\",\"Acceleration y (m/s^2)\",\"Acceleration z "
      "(m/s^2)\",\"Time (s)\",\"Gyroscope x (deg/s)\",\"Gyroscope y (deg/s)\",\"Gyroscope z "
      "(deg/s)\"\n";
  for (int i = 0; i < 10; ++i) {
    const std::string gyro =
        i < 6 ? e_notation(i * 0.03, '.') + ",1.8E2,0E0,-9E1" : "NaN,NaN,NaN,NaN";
    const std::string accel_x = i == 4 ? "NaN" : "0E0";
    text += e_notation(i * 0.02, '.') + "," + accel_x + ",0E0,9.81E0," + gyro + "\n";
  }
  const Recording recording = read_phyphox(Source{text, "multi.csv"});
  const std::vector<core::Sample> accel = of(recording, core::Sensor::kAccelerometer);
  const std::vector<core::Sample> gyro = of(recording, core::Sensor::kGyroscope);
  EXPECT_EQ(accel.size(), 9U) << "the row with a NaN value is skipped";
  ASSERT_EQ(gyro.size(), 6U) << "NaN-padded rows of the shorter group are not samples";
  EXPECT_EQ(gyro[5].t_ns, 150 * kMs);
  EXPECT_NEAR(gyro[0].value.x(), std::numbers::pi, 1e-12);  // 180 deg/s
  EXPECT_NEAR(gyro[0].value.z(), -std::numbers::pi / 2.0, 1e-12);
  bool noted = false;
  for (const std::string& note : recording.report.notes) {
    noted = noted || note.find("1 samples with a NaN value skipped") != std::string::npos;
  }
  EXPECT_TRUE(noted);
}

TEST(PhyphoxImporterTest, ReadsAZippedExportAndSkipsItsMetadata) {
  std::string gyro =
      "\"Time (s)\",\"Gyroscope x (rad/s)\",\"Gyroscope y (rad/s)\",\"Gyroscope z "
      "(rad/s)\",\"Absolute (rad/s)\"\n";
  for (int i = 0; i < 20; ++i) gyro += e_notation(i * 0.01, '.') + ",1E-2,2E-2,3E-2,0E0\n";
  const std::string zip =
      testing::zip_archive({{"Accelerometer.csv", acceleration_csv(',', '.')},
                            {"Gyroscope.csv", gyro},
                            {"meta/device.csv", "\"property\",\"value\"\n\"deviceModel\",\"x\"\n"},
                            {"meta/time.csv", "\"event\",\"experiment time\"\n"}});
  const Recording recording = read_phyphox(Source{zip, "export.zip"});
  EXPECT_EQ(of(recording, core::Sensor::kAccelerometer).size(), 50U);
  EXPECT_EQ(of(recording, core::Sensor::kGyroscope).size(), 20U);
  EXPECT_TRUE(recording.has(core::Sensor::kGyroscope));
}

bool has_note(const Recording& recording, const std::string& text) {
  for (const std::string& note : recording.report.notes) {
    if (note == text) return true;
  }
  return false;
}

// meta/device.csv as phyphox writes it on Android and on iOS: the phone goes into the notes.
TEST(PhyphoxImporterTest, NotesThePhoneFromTheExportsDeviceFile) {
  const std::string android =
      "\"property\",\"value\"\n\"version\",\"1.1.11\"\n\"build\",\"1011001\"\n"
      "\"fileFormat\",\"1.16\"\n\"deviceModel\",\"Pixel 5\"\n\"deviceBrand\",\"google\"\n"
      "\"deviceBoard\",\"redfin\"\n\"deviceManufacturer\",\"Google\"\n\"deviceBaseOS\",\"\"\n"
      "\"deviceCodename\",\"REL\"\n\"deviceRelease\",\"12\"\n";
  const std::string ios =
      "\"property\",\"value\"\n\"version\",\"1.1.9\"\n\"fileFormat\",\"1.15\"\n"
      "\"deviceModel\",\"iPhone12,1\"\n\"deviceBrand\",\"Apple\"\n\"deviceRelease\",\"15.4\"\n";
  for (const auto& [device, expected] :
       {std::pair{android, "phone: google Pixel 5, Android 12 (phyphox 1.1.11)"},
        std::pair{ios, "phone: Apple iPhone12,1, iOS 15.4 (phyphox 1.1.9)"}}) {
    const std::string zip = testing::zip_archive(
        {{"Accelerometer.csv", acceleration_csv(',', '.')}, {"meta/device.csv", device}});
    const Recording recording = read_phyphox(Source{zip, "export.zip"});
    EXPECT_TRUE(has_note(recording, expected)) << expected;
  }
}

ImportError import_error(const std::string& text) {
  try {
    read_phyphox(Source{text, "a.csv"});
  } catch (const ImportError& error) {
    return error;
  }
  ADD_FAILURE() << "expected an ImportError";
  return {"", 0, ""};
}

TEST(PhyphoxImporterTest, RejectsWhatItCannotRead) {
  std::string text = acceleration_csv(',', '.', 5) + "1.0E0,abc,0E0,9.8E0,9.8E0\n";
  ImportError error = import_error(text);
  EXPECT_EQ(error.line(), 7U);
  EXPECT_TRUE(contains(error.reason(), "cell 2 ('abc') is not a number"));

  text = acceleration_csv(',', '.', 5) + "1.0E-2,0E0,0E0,9.8E0,9.8E0\n";
  EXPECT_TRUE(contains(import_error(text).reason(), "is earlier than"));

  text =
      "\"Time (s)\",\"Gyroscope x (rad/s)\",\"Gyroscope y (rad/s)\",\"Gyroscope z (rad/s)\"\n"
      "0E0,0E0,0E0,0E0\n";
  EXPECT_TRUE(contains(import_error(text).reason(), "no acceleration (columns"));

  text = "\"Time (h)\",\"Acceleration x (m/s^2)\"\n";
  EXPECT_TRUE(contains(import_error(text).reason(), "expected s or ms"));

  text =
      "\"Time (s)\",\"Acceleration x (furlong)\",\"Acceleration y (m/s^2)\",\"Acceleration z "
      "(m/s^2)\"\n";
  EXPECT_TRUE(contains(import_error(text).reason(), "not one pedonav converts"));
  EXPECT_TRUE(contains(import_error("").reason(), "empty"));
}

TEST(PhyphoxImporterTest, RejectsAValueThatOverflowsItsUnitConversion) {
  // Found by tests/fuzz/phyphox_fuzz: 1E308 g is finite, 9.80665 × 1E308 m/s² is not.
  const std::string text =
      "\"Time (s)\",\"Acceleration x (g)\",\"Acceleration y (g)\",\"Acceleration z (g)\"\n"
      "0E0,0E0,0E0,1E308\n1E-2,0E0,0E0,1E0\n";
  const ImportError error = import_error(text);
  EXPECT_EQ(error.line(), 2U);
  EXPECT_TRUE(contains(error.reason(), "out of range once converted"));
}

// phyphox's "Acceleration (without g)" export of a walk (tab-separated, quoted, E-notation, with
// its "Absolute acceleration" column) counts the steps of the same walk with gravity, within the
// detector's usual error; the notes say what was put back and that there is no heading.
TEST(PhyphoxImporterTest, CountsTheStepsOfAnAccelerationWithoutGExport) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  std::string text =
      "\"Time (s)\"\t\"Linear Acceleration x (m/s^2)\"\t\"Linear Acceleration y (m/s^2)\"\t"
      "\"Linear Acceleration z (m/s^2)\"\t\"Absolute acceleration (m/s^2)\"\n";
  for (const core::Sample& sample : walk.linear_accelerometer) {
    text += e_notation(core::ns_to_s(sample.t_ns), '.');
    for (int axis = 0; axis < 3; ++axis) text += "\t" + e_notation(sample.value[axis], '.');
    text += "\t" + e_notation(sample.value.norm(), '.') + "\n";
  }
  const Recording recording = read_phyphox(Source{text, "Raw Data.csv"});
  ASSERT_FALSE(recording.has(core::Sensor::kGyroscope));
  const auto notes = recording.report.notes;
  EXPECT_TRUE(std::any_of(notes.begin(), notes.end(), [](const std::string& note) {
    return contains(note, "gravity put back") && contains(note, "no gyroscope: no heading");
  }));

  const auto steps = [](const std::vector<core::Sample>& samples) {
    core::PipelineSettings settings = core::settings_for(core::Mode::kDefault);
    settings.merge.expected_sensors = 1u << static_cast<unsigned>(core::Sensor::kAccelerometer);
    core::Pipeline pipeline(settings);
    pipeline.add(samples);
    pipeline.finish();
    return static_cast<double>(pipeline.summary().steps);
  };
  const double with_gravity = steps(walk.accelerometer);
  const double without_gravity = steps(recording.samples);
  EXPECT_NEAR(without_gravity, with_gravity, 0.05 * with_gravity);
  EXPECT_NEAR(without_gravity, walk.truth.steps, 0.05 * walk.truth.steps);
}

}  // namespace
}  // namespace pedonav::formats

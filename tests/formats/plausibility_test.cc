#include "formats/plausibility.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "core/simulator.h"
#include "formats/import_error.h"
#include "formats/importers.h"
#include "formats/text_fields.h"
#include "tests/formats/test_files.h"

namespace pedonav::formats {
namespace {

using testing::contains;

std::vector<core::Sample> scaled(std::vector<core::Sample> samples, double factor) {
  for (core::Sample& sample : samples) sample.value *= factor;
  return samples;
}

// The reason of the ImportError check_units throws on `samples`, "" when it accepts them.
std::string refusal(std::vector<core::Sample> samples) {
  try {
    check_units(samples, "walk.csv");
  } catch (const ImportError& error) {
    EXPECT_EQ(error.file(), "walk.csv");
    return error.reason();
  }
  return "";
}

TEST(PlausibilityTest, AWalkInMetresPerSecondSquaredAndRadiansPerSecondPassesUntouched) {
  const core::SimulatedWalk walk = core::simulate_walk(core::square_scenario());
  for (const std::vector<core::Sample>& stream : {walk.accelerometer, walk.gyroscope}) {
    std::vector<core::Sample> checked = stream;
    const UnitCheck check = check_units(checked, "walk.csv");
    EXPECT_TRUE(check.notes.empty());
    EXPECT_EQ(check.converted_from, "");
    ASSERT_EQ(checked.size(), stream.size());
    for (std::size_t i = 0; i < stream.size(); ++i) EXPECT_EQ(checked[i].value, stream[i].value);
  }
}

TEST(PlausibilityTest, AnAccelerometerInGOrCentimetresIsConvertedAndSaysSo) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  for (const auto& [unit, per_mps2] : {std::pair{"g", 1.0 / 9.80665}, std::pair{"cm/s²", 100.0}}) {
    std::vector<core::Sample> samples = scaled(walk.accelerometer, per_mps2);
    const UnitCheck check = check_units(samples, "walk.csv");
    EXPECT_EQ(check.converted_from, unit);
    ASSERT_EQ(check.notes.size(), 1u);
    EXPECT_TRUE(contains(check.notes[0], std::string("read as ") + unit));
    for (std::size_t i = 0; i < samples.size(); ++i) {
      EXPECT_LT((samples[i].value - walk.accelerometer[i].value).norm(), 1e-9);
    }
  }
}

TEST(PlausibilityTest, LinearAccelerationIsRefusedNamingTheCause) {
  // The phyphox 'Acceleration (without g)' walk of the issue: median |a| 0.03 m/s².
  std::vector<core::Sample> linear;
  for (int i = 0; i < 500; ++i) {
    const double phase = 0.2 * i;
    linear.push_back({i * 10'000'000LL, core::Sensor::kAccelerometer,
                      Eigen::Vector3d(0.03 * std::sin(phase), 0.01, 0.02 * std::cos(phase))});
  }
  const std::string reason = refusal(linear);
  EXPECT_TRUE(contains(reason, "linear acceleration with gravity removed")) << reason;
  EXPECT_TRUE(contains(reason, "Acceleration (with g)")) << reason;
}

TEST(PlausibilityTest, AnAccelerometerInNoKnownUnitIsRefused) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::vector<core::Sample> samples = scaled(walk.accelerometer, 0.3);
  std::vector<double> norms;
  for (const core::Sample& sample : samples) norms.push_back(sample.value.norm());
  std::sort(norms.begin(), norms.end());
  const double median = norms[(norms.size() - 1) / 2];
  ASSERT_GT(median, 2.0);
  ASSERT_LT(median, 3.5);
  const std::string reason = refusal(samples);
  EXPECT_TRUE(contains(reason, "expected about 9.8 m/s²")) << reason;
  EXPECT_TRUE(contains(reason, "median |a| is " + format_significant(median, 3))) << reason;
}

TEST(PlausibilityTest, AGyroscopeBeyondAnyPhonesRangeIsDegreesPerSecond) {
  const core::SimulatedWalk walk = core::simulate_walk(core::square_scenario());  // four turns
  std::vector<core::Sample> samples = scaled(walk.gyroscope, 180.0 / std::numbers::pi);
  const UnitCheck check = check_units(samples, "walk.csv");
  ASSERT_EQ(check.converted_from, "°/s") << "the square walk's turns must exceed 35 °/s";
  for (std::size_t i = 0; i < samples.size(); ++i) {
    EXPECT_LT((samples[i].value - walk.gyroscope[i].value).norm(), 1e-12);
  }
  // Fast but possible in rad/s: kept, with a doubt in the notes.
  std::vector<core::Sample> fast = walk.gyroscope;
  for (core::Sample& sample : fast) sample.value = Eigen::Vector3d(0.0, 0.0, 20.0);
  const UnitCheck doubt = check_units(fast, "walk.csv");
  EXPECT_EQ(doubt.converted_from, "");
  ASSERT_EQ(doubt.notes.size(), 1u);
  EXPECT_TRUE(contains(doubt.notes[0], "if the gyroscope is in °/s"));
}

// Every importer assembles its recording through the check: here the csv one, on the unquoted
// phyphox linear-acceleration export that used to give 0 steps without a word, and on a file in g.
TEST(PlausibilityTest, ImportsCheckEveryStream) {
  const auto dir = testing::test_dir();
  std::string linear =
      "Time (s),Linear Acceleration x (m/s^2),Linear Acceleration y (m/s^2),"
      "Linear Acceleration z (m/s^2)\n";
  std::string in_g = "t,x,y,z\n";
  for (int i = 0; i < 200; ++i) {
    const std::string t = std::to_string(0.01 * i);
    linear += t + ",1.2E-2,-3.0E-2," + (i % 2 == 0 ? "2.0E-2" : "-1.0E-2") + "\n";
    in_g += t + ",0.01,0.02," + (i % 2 == 0 ? "1.01" : "0.99") + "\n";
  }
  ImportRequest request;
  request.accelerometer = testing::write_file(dir / "Raw Data.csv", linear);
  try {
    import_recording(request);
    ADD_FAILURE() << "linear acceleration was accepted";
  } catch (const ImportError& error) {
    EXPECT_TRUE(contains(error.what(), "Raw Data.csv")) << error.what();
    EXPECT_TRUE(contains(error.reason(), "linear acceleration")) << error.what();
  }
  request.accelerometer = testing::write_file(dir / "acc.csv", in_g);
  const Recording recording = import_recording(request);
  ASSERT_EQ(recording.report.streams.size(), 1u);
  EXPECT_TRUE(contains(recording.report.streams[0].units, "converted from g"));
  ASSERT_FALSE(recording.report.notes.empty());
  EXPECT_TRUE(contains(recording.report.notes.back(), "read as g and converted to m/s²"));
  EXPECT_NEAR(recording.samples[0].value.z(), 1.01 * 9.80665, 1e-9);
}

// Linear acceleration whose median |a| happens to be about 1 m/s² is not read as an accelerometer
// in g: with gravity in it a second's mean keeps the median's size, a walk's bounce averages out.
TEST(PlausibilityTest, TellsLinearAccelerationFromAnAccelerometerInG) {
  std::vector<core::Sample> bounce;
  std::vector<core::Sample> in_g;
  for (int i = 0; i < 1000; ++i) {
    const double t_s = 0.01 * i;
    const double wave = std::sin(2.0 * std::numbers::pi * 1.8 * t_s);  // 1.8 steps a second
    const std::int64_t t_ns = static_cast<std::int64_t>(i) * 10'000'000;
    bounce.push_back({t_ns, core::Sensor::kAccelerometer, Eigen::Vector3d(0.2, 0.3, 1.4 * wave)});
    in_g.push_back(
        {t_ns, core::Sensor::kAccelerometer, Eigen::Vector3d(0.02, 0.03, 1.0 + 0.14 * wave)});
  }
  try {
    check_units(bounce, "linear.csv");
    ADD_FAILURE() << "linear acceleration was converted as g";
  } catch (const ImportError& error) {
    EXPECT_TRUE(contains(error.reason(), "linear acceleration with gravity removed"))
        << error.what();
    EXPECT_TRUE(contains(error.reason(), "--linear-acceleration")) << error.what();
  }
  EXPECT_EQ(check_units(in_g, "in_g.csv").converted_from, "g");
}

// The live check waits for two seconds of a sensor, checks them once, and then ignores the rest.
TEST(PlausibilityTest, UnitWatchChecksTheFirstSecondsOnce) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  UnitWatch good;
  good.add(walk.accelerometer);
  good.add(walk.gyroscope);
  EXPECT_TRUE(good.checked(core::Sensor::kAccelerometer));
  EXPECT_TRUE(good.checked(core::Sensor::kGyroscope));
  EXPECT_TRUE(good.warnings().empty());

  UnitWatch linear;
  const std::span<const core::Sample> all(walk.linear_accelerometer);
  linear.add(all.first(50));  // one second at 50 Hz
  EXPECT_FALSE(linear.checked(core::Sensor::kAccelerometer));
  EXPECT_TRUE(linear.warnings().empty());
  linear.add(all.subspan(50));
  ASSERT_EQ(linear.warnings().size(), 1u);
  EXPECT_TRUE(contains(linear.warnings()[0], "accelerometer: "));
  EXPECT_TRUE(contains(linear.warnings()[0], "linear acceleration")) << linear.warnings()[0];
  EXPECT_TRUE(linear.checked(core::Sensor::kAccelerometer));
  EXPECT_FALSE(linear.checked(core::Sensor::kGyroscope));  // none yet
  linear.finish();
  EXPECT_TRUE(linear.checked(core::Sensor::kGyroscope));
  EXPECT_EQ(linear.warnings().size(), 1u);

  std::vector<core::Sample> degrees = walk.gyroscope;
  for (core::Sample& sample : degrees) sample.value *= 180.0 / std::numbers::pi * 30.0;
  UnitWatch fast;
  fast.add(degrees);
  ASSERT_EQ(fast.warnings().size(), 1u);
  EXPECT_TRUE(contains(fast.warnings()[0], "gyroscope: the values look like °/s"))
      << fast.warnings()[0];
  EXPECT_EQ(fast.contradiction(), fast.warnings()[0]);
  EXPECT_EQ(linear.contradiction(), linear.warnings()[0]);

  // A quick turn in the first seconds is a doubt an import notes, not a contradiction.
  std::vector<core::Sample> turn;
  for (std::int64_t i = 0; i < 250; ++i) {  // 2.5 s at 100 Hz, turning at 15 rad/s
    turn.push_back({i * 10'000'000, core::Sensor::kGyroscope, Eigen::Vector3d(0.0, 0.0, 15.0)});
  }
  UnitWatch doubt;
  doubt.add(turn);
  ASSERT_EQ(doubt.warnings().size(), 1u) << (doubt.warnings().empty() ? "" : doubt.warnings()[0]);
  EXPECT_TRUE(doubt.contradiction().empty()) << doubt.contradiction();
  EXPECT_TRUE(good.contradiction().empty());
}

}  // namespace
}  // namespace pedonav::formats

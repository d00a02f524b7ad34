#include "formats/sample_stream.h"

#include <gtest/gtest.h>

#include <vector>

#include "formats/import_error.h"

namespace pedonav::formats {
namespace {

constexpr std::int64_t kMs = 1'000'000;

std::vector<TimedRow> rows(const std::vector<std::pair<std::int64_t, double>>& t_ms_and_x) {
  std::vector<TimedRow> out;
  std::size_t line = 1;
  for (const auto& [t_ms, x] : t_ms_and_x) out.push_back({t_ms * kMs, {x, 0.0, 9.8}, line++});
  return out;
}

TEST(SampleStreamTest, KeepsStrictlyIncreasingRowsAsTheyAre) {
  const SensorStream stream =
      finish_stream(rows({{0, 1}, {20, 2}, {40, 3}}), core::Sensor::kGyroscope);
  ASSERT_EQ(stream.samples.size(), 3U);
  EXPECT_EQ(stream.samples[2].t_ns, 40 * kMs);
  EXPECT_EQ(stream.samples[2].sensor, core::Sensor::kGyroscope);
  EXPECT_DOUBLE_EQ(stream.timing.median_rate_hz, 50.0);
  EXPECT_EQ(stream.timing.spread_samples + stream.timing.duplicate_rows, 0U);
}

TEST(SampleStreamTest, SpreadsEachBurstBackFromItsTimestamp) {
  // Bursts of 4 every 80 ms (as Navigine's Xiaomi logs): 20 ms apart, ending at each stamp.
  const SensorStream stream = finish_stream(
      rows({{0, 1}, {0, 2}, {0, 3}, {0, 4}, {80, 5}, {80, 6}, {80, 7}, {80, 8}, {160, 9}}),
      core::Sensor::kAccelerometer);
  ASSERT_EQ(stream.samples.size(), 9U);
  const std::vector<std::int64_t> expected_ms = {-60, -40, -20, 0, 20, 40, 60, 80, 160};
  for (std::size_t i = 0; i < expected_ms.size(); ++i) {
    EXPECT_EQ(stream.samples[i].t_ns, expected_ms[i] * kMs) << i;
    EXPECT_EQ(stream.samples[i].value.x(), static_cast<double>(i + 1)) << i;
  }
  EXPECT_EQ(stream.timing.spread_samples, 6U);
}

TEST(SampleStreamTest, DropsRowsLoggedTwiceButKeepsDistinctReadings) {
  const SensorStream stream = finish_stream(rows({{0, 1}, {0, 1}, {10, 2}, {10, 3}, {20, 4}}),
                                            core::Sensor::kAccelerometer);
  EXPECT_EQ(stream.timing.duplicate_rows, 1U);
  EXPECT_EQ(stream.timing.spread_samples, 1U);
  ASSERT_EQ(stream.samples.size(), 4U);
  EXPECT_EQ(stream.samples[1].t_ns, 5 * kMs);
}

TEST(SampleStreamTest, KeepsTheFirstWhenThereIsNoNanosecondToSpreadInto) {
  std::vector<TimedRow> same = {{7, {1, 0, 0}, 1}, {7, {2, 0, 0}, 2}};
  const SensorStream stream = finish_stream(same, core::Sensor::kAccelerometer);
  ASSERT_EQ(stream.samples.size(), 1U);
  EXPECT_EQ(stream.timing.unspread_rows, 1U);
  EXPECT_EQ(stream.samples[0].value.x(), 1.0);
}

TEST(SampleStreamTest, CollectorNamesTheLineOfATimestampGoingBack) {
  RowCollector collector("log.txt", "GYRO");
  collector.add(2'500'000'000, Eigen::Vector3d::Zero(), 10);
  try {
    collector.add(2'000'000'000, Eigen::Vector3d::Zero(), 11);
    FAIL() << "expected an ImportError";
  } catch (const ImportError& error) {
    EXPECT_STREQ(error.what(),
                 "log.txt:11: GYRO timestamp 2 s is earlier than 2.5 s on line 10; expected each "
                 "sensor's timestamps in non-decreasing order");
  }
}

TEST(SampleStreamTest, FormatsSecondsWithoutTrailingZeros) {
  EXPECT_EQ(format_seconds(0), "0");
  EXPECT_EQ(format_seconds(-1'000), "-0.000001");
  EXPECT_EQ(format_seconds(65'093'547'700'000), "65093.5477");
}

}  // namespace
}  // namespace pedonav::formats

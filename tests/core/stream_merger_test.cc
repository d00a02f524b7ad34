#include "core/stream_merger.h"

#include <gtest/gtest.h>

#include <vector>

namespace pedonav::core {
namespace {

Sample accel(std::int64_t t_ns) { return {t_ns, Sensor::kAccelerometer, Eigen::Vector3d::Zero()}; }
Sample gyro(std::int64_t t_ns) { return {t_ns, Sensor::kGyroscope, Eigen::Vector3d::Zero()}; }

std::vector<Sample> drain(StreamMerger& merger) {
  std::vector<Sample> out;
  while (const std::optional<Sample> sample = merger.pop()) out.push_back(*sample);
  return out;
}

TEST(StreamMergerTest, OrdersABatchThatListsOneSensorAfterTheOther) {
  StreamMerger merger;
  for (const std::int64_t t : {0, 20, 40, 60}) merger.push(accel(t));
  EXPECT_TRUE(drain(merger).empty());  // the gyroscope might still have earlier samples
  for (const std::int64_t t : {5, 25, 45, 65}) merger.push(gyro(t));
  std::vector<Sample> out = drain(merger);
  while (const std::optional<Sample> sample = merger.pop_flush()) out.push_back(*sample);
  ASSERT_EQ(out.size(), 8u);
  for (std::size_t i = 1; i < out.size(); ++i) EXPECT_LE(out[i - 1].t_ns, out[i].t_ns);
  EXPECT_EQ(out.front().sensor, Sensor::kAccelerometer);
  EXPECT_EQ(out.back().t_ns, 65);
}

TEST(StreamMergerTest, HoldsTheLatestSampleUntilTheOtherSensorCatchesUp) {
  StreamMerger merger;
  merger.push(accel(0));
  merger.push(gyro(10));
  merger.push(accel(20));
  const std::vector<Sample> out = drain(merger);
  ASSERT_EQ(out.size(), 2u);  // 0 and 10; 20 waits for a gyroscope sample at or after it
  EXPECT_EQ(out[1].t_ns, 10);
}

TEST(StreamMergerTest, ASilentSensorStopsBlockingAfterTheHoldTime) {
  StreamMerger merger({.expected_sensors = 0b11, .max_hold_s = 1.0});
  for (int i = 0; i <= 150; ++i) merger.push(accel(i * 10'000'000LL));  // 1.5 s, no gyroscope
  const std::vector<Sample> out = drain(merger);
  EXPECT_EQ(out.size(), 50u);  // samples more than 1 s older than the newest
}

TEST(StreamMergerTest, DropsAndCountsSamplesOlderThanWhatWasReleased) {
  StreamMerger merger;
  merger.push(accel(100));
  merger.push(gyro(200));
  ASSERT_EQ(drain(merger).size(), 1u);
  merger.push(gyro(50));  // before the released accelerometer sample at 100
  EXPECT_EQ(merger.state().late, 1u);
  merger.push(accel(300));
  EXPECT_EQ(drain(merger).size(), 1u);  // 200
}

TEST(StreamMergerTest, AnUnexpectedSensorNeverBlocks) {
  StreamMerger merger({.expected_sensors = 0b01, .max_hold_s = 5.0});
  merger.push(accel(0));
  merger.push(accel(10));
  EXPECT_EQ(drain(merger).size(), 2u);
}

}  // namespace
}  // namespace pedonav::core

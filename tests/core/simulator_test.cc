#include "core/simulator.h"

#include <gtest/gtest.h>

#include "core/attitude.h"
#include "core/ins.h"
#include "tests/core/test_walks.h"

namespace pedonav::core {
namespace {

WalkScenario ideal(WalkScenario scenario, double rate_hz) {
  scenario.sensor_errors = {};
  scenario.accel_noise_mps2 = 0.0;
  scenario.gyro_noise_radps = 0.0;
  scenario.timing_jitter = 0.0;
  scenario.accel_rate_hz = rate_hz;
  scenario.gyro_rate_hz = rate_hz;
  return scenario;
}

TEST(SimulatorTest, CorridorIsThePapersExperiment) {
  const SimulatedWalk walk = simulate_walk(corridor_scenario());
  EXPECT_EQ(walk.truth.steps, 88);
  EXPECT_NEAR(walk.truth.distance_m, 66.0, 0.5);
  EXPECT_NEAR(walk.truth.duration_s, 51.7, 1e-9);
  EXPECT_NEAR(static_cast<double>(walk.accelerometer.size()), 51.7 * 50.0, 2.0);
  EXPECT_NEAR(static_cast<double>(walk.gyroscope.size()), 51.7 * 67.0, 2.0);
  EXPECT_EQ(walk.truth.step_t_ns.size(), 88u);
}

TEST(SimulatorTest, SameSeedSameRecordingOtherSeedOtherNoise) {
  WalkScenario scenario = corridor_scenario();
  const SimulatedWalk a = simulate_walk(scenario);
  const SimulatedWalk b = simulate_walk(scenario);
  scenario.seed = 2;
  const SimulatedWalk c = simulate_walk(scenario);
  ASSERT_EQ(a.accelerometer.size(), b.accelerometer.size());
  EXPECT_EQ(a.accelerometer[100].value, b.accelerometer[100].value);
  EXPECT_EQ(a.gyroscope[100].t_ns, b.gyroscope[100].t_ns);
  EXPECT_NE(a.accelerometer[100].value, c.accelerometer[100].value);
}

TEST(SimulatorTest, TimestampsIncreaseWithJitter) {
  const SimulatedWalk walk = simulate_walk(corridor_scenario());
  std::int64_t min_dt = INT64_MAX;
  std::int64_t max_dt = 0;
  for (std::size_t i = 1; i < walk.accelerometer.size(); ++i) {
    const std::int64_t dt = walk.accelerometer[i].t_ns - walk.accelerometer[i - 1].t_ns;
    min_dt = std::min(min_dt, dt);
    max_dt = std::max(max_dt, dt);
  }
  EXPECT_GT(min_dt, 0);
  EXPECT_GT(max_dt - min_dt, 1'000'000);  // irregular, as phones deliver
}

TEST(SimulatorTest, PhoneAtRestReadsGravityOnly) {
  const SimulatedWalk walk = simulate_walk(ideal(corridor_scenario(), 50.0));
  const Eigen::Vector3d first = walk.accelerometer.front().value;
  EXPECT_NEAR(first.norm(), kStandardGravityMps2, 1e-9);
  EXPECT_LT(walk.gyroscope.front().value.norm(), 1e-12);
}

// The strongest check of the synthesised signals: integrating ideal sensors with an exact
// strapdown mechanisation must land where the walker's path ends, so forces and rates are
// consistent derivatives of one motion.
void expect_ideal_sensors_reproduce_the_path(const WalkScenario& scenario) {
  const SimulatedWalk walk = simulate_walk(ideal(scenario, 1000.0));
  AttitudeEstimator attitude;
  InertialNavigator ins;
  for (const Sample& sample : interleaved(walk)) {
    if (sample.sensor == Sensor::kGyroscope) {
      attitude.update(sample.t_ns, sample.value);
      continue;
    }
    if (!attitude.state().initialized) attitude.initialize(sample.value);
    ins.update(sample.t_ns, attitude.world_from_body(), sample.value);
  }
  const Eigen::Vector2d end = ins.state().position_m.head<2>();
  EXPECT_LT((end - walk.truth.final_position_m).norm(), 0.3) << scenario.name;
  EXPECT_LT(ins.state().velocity_mps.norm(), 0.05) << scenario.name;
}

TEST(SimulatorTest, IdealSensorsReproduceTheCorridorPath) {
  expect_ideal_sensors_reproduce_the_path(corridor_scenario());
}

TEST(SimulatorTest, IdealSensorsReproduceTheSquarePath) {
  expect_ideal_sensors_reproduce_the_path(square_scenario());
}

TEST(SimulatorTest, ScenariosAreFoundByName) {
  EXPECT_EQ(scenario_by_name("square")->turns.size(), 3u);
  EXPECT_FALSE(scenario_by_name("marathon").has_value());
}

}  // namespace
}  // namespace pedonav::core

// What is a walk and what is not, through the whole default-mode pipeline: a gentle walk is
// counted, a still phone, a car ride and a shaken phone are not.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "core/pipeline.h"
#include "core/simulator.h"
#include "tests/core/test_walks.h"

namespace pedonav::core {
namespace {

constexpr double kG = 9.80665;

std::uint64_t count_steps(const std::vector<Sample>& samples,
                          const PipelineSettings& settings = settings_for(Mode::kDefault)) {
  Pipeline pipeline(settings);
  pipeline.add(samples);
  pipeline.finish();
  return pipeline.summary().steps;
}

// An accelerometer at rate_hz for duration_s: gravity on z plus `motion` (m/s², phone frame) plus
// white noise of 0.03 m/s² per axis.
template <typename Motion>
std::vector<Sample> accelerometer(double rate_hz, double duration_s, Motion motion,
                                  std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.03);
  std::vector<Sample> samples;
  for (int i = 0; i < static_cast<int>(duration_s * rate_hz); ++i) {
    const double t_s = i / rate_hz;
    const Eigen::Vector3d value = Eigen::Vector3d(0.0, 0.0, kG) + motion(t_s) +
                                  Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    samples.push_back({static_cast<std::int64_t>(t_s * kNsPerS), Sensor::kAccelerometer, value});
  }
  return samples;
}

TEST(WalkDetectionTest, AGentleWalkIsCounted) {
  // A slow, smooth walker holding the phone softly: a tenth of the usual bounce. The smoothed
  // magnitude's σ stays far below the 0.4 m/s² that once meant "still".
  WalkScenario scenario = corridor_scenario();
  scenario.vertical_accel_mps2 = 0.5;
  scenario.forward_accel_mps2 = 0.2;
  scenario.lateral_accel_mps2 = 0.1;
  scenario.wobble_rad = 0.005;
  scenario.accel_rate_hz = 100.0;
  const SimulatedWalk walk = simulate_walk(scenario);
  const std::vector<Sample> samples = interleaved(walk);
  EXPECT_NEAR(static_cast<double>(count_steps(samples)), walk.truth.steps, 3.0);

  PipelineSettings energy_gate = settings_for(Mode::kDefault);
  energy_gate.adaptive_steps.min_sigma_mps2 = 0.4;  // the absolute gate this replaced
  EXPECT_LT(count_steps(samples, energy_gate), walk.truth.steps / 4);
}

TEST(WalkDetectionTest, APhoneLyingStillForAMinuteTakesNoStep) {
  for (const double rate_hz : {25.0, 100.0, 500.0}) {
    const auto still = [](double) { return Eigen::Vector3d::Zero(); };
    EXPECT_EQ(count_steps(accelerometer(rate_hz, 60.0, still, 1)), 0U) << rate_hz << " Hz";
  }
}

TEST(WalkDetectionTest, ACarRideIsNotAWalk) {
  // A phone on a seat: the engine's and the road's vibration (band-limited noise), and bumps at
  // random times, for ten minutes.
  std::mt19937_64 rng(4);
  std::normal_distribution<double> white(0.0, 1.0);
  std::exponential_distribution<double> bump_gap(0.7);  // a bump every 1.4 s on average
  Eigen::Vector3d vibration = Eigen::Vector3d::Zero();
  double next_bump_s = bump_gap(rng);
  double bump_s = -10.0;
  double bump_mps2 = 0.0;
  const auto car = [&](double t_s) {
    // First-order low-pass of white noise, 2 Hz corner at 100 Hz: σ ≈ 0.4 m/s² per axis.
    const Eigen::Vector3d drive(white(rng), white(rng), white(rng));
    vibration += 0.12 * (1.6 * drive - vibration);
    if (t_s >= next_bump_s) {
      bump_s = t_s;
      bump_mps2 = 1.0 + 2.0 * std::abs(white(rng));
      next_bump_s = t_s + bump_gap(rng);
    }
    const double since_s = t_s - bump_s;
    const double bump = since_s < 0.3 ? bump_mps2 * std::sin(std::numbers::pi * since_s / 0.15) *
                                            std::exp(-since_s / 0.1)
                                      : 0.0;
    return Eigen::Vector3d(vibration.x(), vibration.y(), vibration.z() + bump);
  };
  const std::vector<Sample> ride = accelerometer(100.0, 600.0, car, 2);
  // Ten minutes at a walking cadence would be ~1,000 steps.
  EXPECT_EQ(count_steps(ride), 0U);
}

TEST(WalkDetectionTest, APhoneShakenByHandIsNotAWalk) {
  // Shaken hard at 4-6 Hz (faster than anyone steps), the rate wandering, for a minute.
  const auto shake = [](double t_s) {
    const double phase = 2.0 * std::numbers::pi * (5.0 * t_s + 0.8 * std::sin(0.5 * t_s));
    return Eigen::Vector3d(8.0 * std::sin(phase), 2.0 * std::cos(phase), 4.0 * std::sin(phase));
  };
  EXPECT_EQ(count_steps(accelerometer(100.0, 60.0, shake, 3)), 0U);
}

}  // namespace
}  // namespace pedonav::core

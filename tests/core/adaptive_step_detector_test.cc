#include "core/adaptive_step_detector.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "core/pipeline.h"
#include "core/sample.h"
#include "core/simulator.h"
#include "tests/core/test_walks.h"

namespace pedonav::core {
namespace {

// Counts the steps in a gait-like magnitude g + A·sin(2π·f·t) sampled at rate_hz for duration_s.
int count_sine(AdaptiveStepDetector& detector, double rate_hz, double duration_s, double step_hz,
               double amplitude_mps2, double t0_s = 0.0) {
  int steps = 0;
  const int samples = static_cast<int>(duration_s * rate_hz);
  for (int i = 0; i < samples; ++i) {
    const double t_s = t0_s + i / rate_hz;
    const double magnitude =
        9.81 + amplitude_mps2 * std::sin(2.0 * std::numbers::pi * step_hz * t_s);
    steps += detector.update(static_cast<std::int64_t>(t_s * kNsPerS), magnitude);
  }
  return steps;
}

TEST(AdaptiveStepDetectorTest, CountsOneStepPerCycleAtAnyRate) {
  for (const double rate_hz : {50.0, 100.0, 500.0}) {
    AdaptiveStepDetector detector;
    // 20 s at 1.8 steps/s = 36 cycles; the variance needs about a cycle to build up.
    const int steps = count_sine(detector, rate_hz, 20.0, 1.8, 2.0);
    EXPECT_NEAR(steps, 36, 1) << rate_hz << " Hz";
    EXPECT_EQ(detector.state().steps, static_cast<std::uint64_t>(steps));
  }
}

TEST(AdaptiveStepDetectorTest, AdaptsToWeakSteps) {
  // 0.8 m/s² peaks never reach the paper's T = 10.8 m/s² but are steps all the same.
  AdaptiveStepDetector detector;
  EXPECT_NEAR(count_sine(detector, 100.0, 20.0, 1.8, 0.8), 36, 2);
}

TEST(AdaptiveStepDetectorTest, CountsNothingWhileStill) {
  AdaptiveStepDetector detector;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.05);
  int steps = 0;
  for (int i = 0; i < 3000; ++i) {
    steps += detector.update(std::int64_t{i} * 10'000'000, 9.81 + noise(rng));
  }
  EXPECT_EQ(steps, 0);
  EXPECT_LT(detector.state().sigma_mps2, 0.4);
}

TEST(AdaptiveStepDetectorTest, IgnoresCyclesFasterThanTheMinimumInterval) {
  // 5 cycles/s (0.2 s apart) is faster than any walk: at most every other one is a step.
  AdaptiveStepDetector detector({.min_interval_s = 0.3});
  EXPECT_LE(count_sine(detector, 100.0, 10.0, 5.0, 2.0), 26);
  EXPECT_GT(detector.state().rejected, 20u);
}

TEST(AdaptiveStepDetectorTest, DoesNotCountALonePeak) {
  AdaptiveStepDetector detector;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.05);  // a still phone, smoothed
  int steps = 0;
  for (int i = 0; i < 1000; ++i) {
    const double bump = (i >= 500 && i < 520) ? 6.0 : 0.0;  // one knock, then stillness
    steps += detector.update(std::int64_t{i} * 10'000'000, 9.81 + noise(rng) + bump);
  }
  EXPECT_EQ(steps, 0);
}

TEST(AdaptiveStepDetectorTest, ReportsPeakAndTroughOfTheStep) {
  AdaptiveStepDetector detector;
  count_sine(detector, 100.0, 10.0, 2.0, 1.5);
  EXPECT_NEAR(detector.state().peak_mps2, 9.81 + 1.5, 0.01);
  EXPECT_NEAR(detector.state().trough_mps2, 9.81 - 1.5, 0.01);
}

TEST(AdaptiveStepDetectorTest, CopyForksExactly) {
  AdaptiveStepDetector original;
  count_sine(original, 100.0, 5.0, 1.8, 2.0);
  AdaptiveStepDetector copy = original;
  EXPECT_EQ(count_sine(original, 100.0, 5.0, 1.8, 2.0, 5.0),
            count_sine(copy, 100.0, 5.0, 1.8, 2.0, 5.0));
  EXPECT_EQ(original.state().steps, copy.state().steps);
  EXPECT_EQ(original.state().mean_mps2, copy.state().mean_mps2);
}

TEST(AdaptiveStepDetectorTest, DefaultModeCountsTheSimulatedWalksAtBothRates) {
  for (const double rate_hz : {50.0, 200.0}) {
    WalkScenario scenario = corridor_scenario();
    scenario.accel_rate_hz = rate_hz;
    scenario.seed = 11;
    const SimulatedWalk walk = simulate_walk(scenario);
    PipelineSettings settings = settings_for(Mode::kDefault);
    settings.step_length_model = StepLengthModel::kWeinberg;
    settings.calibration = scenario.sensor_errors;
    Pipeline pipeline(settings);
    pipeline.add(interleaved(walk));
    pipeline.finish();
    EXPECT_NEAR(static_cast<double>(pipeline.summary().steps), walk.truth.steps, 1.0) << rate_hz;
    // Weinberg with the fitted K: within 10 % of the simulated distance (its gait is not
    // Weinberg's).
    EXPECT_NEAR(pipeline.summary().distance_m, walk.truth.distance_m, 0.1 * walk.truth.distance_m);
  }
}

TEST(AdaptiveStepDetectorTest, TheSecondStepConfirmsTheFirstAtItsOwnTime) {
  AdaptiveStepDetector detector;
  std::int64_t first_returned_t_ns = -1;
  for (int i = 0; i < 1000 && first_returned_t_ns < 0; ++i) {
    const double t_s = i / 100.0;
    const double magnitude = 9.81 + 2.0 * std::sin(2.0 * std::numbers::pi * 1.8 * t_s);
    if (detector.update(static_cast<std::int64_t>(t_s * kNsPerS), magnitude) == 2) {
      first_returned_t_ns = static_cast<std::int64_t>(t_s * kNsPerS);
    }
  }
  ASSERT_GE(first_returned_t_ns, 0);
  // One cycle (1 / 1.8 s) before the second step, within 10 % (the band still settles at first).
  EXPECT_NEAR(static_cast<double>(first_returned_t_ns - detector.state().first_step_t_ns) / kNsPerS,
              1.0 / 1.8, 0.1 / 1.8);
  EXPECT_EQ(detector.state().last_step_t_ns, first_returned_t_ns);
}

TEST(WeinbergTest, GrowsWithTheFourthRootOfTheRange) {
  EXPECT_DOUBLE_EQ(weinberg_length_m(0.5, 16.0), 1.0);
  EXPECT_DOUBLE_EQ(weinberg_length_m(0.48, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(weinberg_length_m(0.48, -1.0), 0.0);
  EXPECT_NEAR(weinberg_length_m(0.48, 81.0), 1.44, 1e-12);
}

}  // namespace
}  // namespace pedonav::core

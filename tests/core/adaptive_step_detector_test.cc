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
  EXPECT_NEAR(detector.step(0).peak_mps2, 9.81 + 1.5, 0.01);
  EXPECT_NEAR(detector.step(0).trough_mps2, 9.81 - 1.5, 0.01);
  EXPECT_NEAR(detector.step(0).interval_s, 0.5, 0.01);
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

TEST(AdaptiveStepDetectorTest, RegularCandidatesConfirmAWalkAtTheirOwnTimes) {
  for (const int confirm_steps : {2, 4}) {
    // Every candidate strong (weak_sigma 0), so confirm_steps of them start the walk.
    AdaptiveStepDetector detector({.weak_sigma_mps2 = 0.0, .confirm_steps = confirm_steps});
    std::int64_t returned_t_ns = -1;
    int returned = 0;
    for (int i = 0; i < 1000 && returned == 0; ++i) {
      const double t_s = i / 100.0;
      const double magnitude = 9.81 + 2.0 * std::sin(2.0 * std::numbers::pi * 1.8 * t_s);
      returned = detector.update(static_cast<std::int64_t>(t_s * kNsPerS), magnitude);
      returned_t_ns = static_cast<std::int64_t>(t_s * kNsPerS);
    }
    ASSERT_EQ(returned, confirm_steps);
    EXPECT_EQ(detector.step(confirm_steps - 1).t_ns, returned_t_ns);
    EXPECT_EQ(detector.state().last_step_t_ns, returned_t_ns);
    for (int k = 1; k < confirm_steps; ++k) {
      // One cycle (1 / 1.8 s) apart, within 10 % (the band still settles at first).
      EXPECT_NEAR(static_cast<double>(detector.step(k).t_ns - detector.step(k - 1).t_ns) / kNsPerS,
                  1.0 / 1.8, 0.1 / 1.8);
      EXPECT_NEAR(detector.step(k).interval_s, 1.0 / 1.8, 0.1 / 1.8);
    }
    EXPECT_EQ(detector.step(0).interval_s, detector.step(1).interval_s);
  }
}

TEST(AdaptiveStepDetectorTest, StepsConfirmedTogetherKeepTheHeadingTheyWereTakenAt) {
  AdaptiveStepDetector detector({.weak_sigma_mps2 = 0.0, .confirm_steps = 4});
  int returned = 0;
  for (int i = 0; i < 1000 && returned == 0; ++i) {
    const double t_s = i / 100.0;
    const double magnitude = 9.81 + 2.0 * std::sin(2.0 * std::numbers::pi * 1.8 * t_s);
    returned = detector.update(static_cast<std::int64_t>(t_s * kNsPerS), magnitude,
                               /*heading_rad=*/t_s);  // turning at 1 rad/s
  }
  ASSERT_EQ(returned, 4);
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(detector.step(k).heading_rad, ns_to_s(detector.step(k).t_ns), 0.011) << k;
  }
}

TEST(AdaptiveStepDetectorTest, IrregularCandidatesAreNotAWalk) {
  // Knocks (up, then down) 0.4, 1.2, 0.5, 1.5, ... s apart: each gap a walking cadence, but no two
  // alike. Two of them would confirm each other; three at a regular rhythm are needed.
  const auto run = [](int confirm_steps) {
    AdaptiveStepDetector detector({.min_sigma_mps2 = 0.05, .confirm_steps = confirm_steps});
    std::mt19937 rng(5);
    std::normal_distribution<double> noise(0.0, 0.02);
    const double gaps_s[] = {0.4, 1.2, 0.5, 1.5, 0.45, 1.3};
    int steps = 0;
    double knock_s = 1.0;
    int knock = 0;
    for (int i = 0; i < 6000; ++i) {
      const double t_s = i / 100.0;
      if (t_s >= knock_s + 0.08) knock_s += gaps_s[knock++ % 6];
      const double since_s = t_s - knock_s;
      const double shape = since_s < 0.0 ? 0.0 : (since_s < 0.04 ? 3.0 : -3.0);
      steps += detector.update(static_cast<std::int64_t>(t_s * kNsPerS), 9.81 + noise(rng) + shape);
    }
    return std::pair{steps, detector.state().rejected};
  };
  EXPECT_GT(run(2).first, 20);
  const auto [steps, rejected] = run(3);
  EXPECT_EQ(steps, 0);
  EXPECT_GT(rejected, 40U);
}

TEST(AdaptiveStepDetectorTest, ASecondBumpWithinTheStepIsNotAStep) {
  // Steps 0.55 s apart; after 10 s each gets a second, smaller bump 0.2 s after it (a trouser
  // pocket's thigh swing).
  const auto run = [](double min_interval_fraction, bool second_bumps = true) {
    AdaptiveStepDetector detector(
        {.min_interval_s = 0.15, .min_interval_fraction = min_interval_fraction});
    int steps = 0;
    for (int i = 0; i < 2000; ++i) {
      const double t_s = i / 100.0;
      const double phase_s = std::fmod(t_s, 0.55);
      const double second =
          t_s < 10.0 || !second_bumps ? 0.0 : 2.0 * std::exp(-std::pow((phase_s - 0.3) / 0.04, 2));
      const double bump = 3.0 * std::exp(-std::pow((phase_s - 0.1) / 0.04, 2)) + second;
      steps += detector.update(static_cast<std::int64_t>(t_s * kNsPerS), 9.81 + bump);
    }
    return steps;
  };
  const int steps = run(0.6, /*second_bumps=*/false);
  EXPECT_NEAR(steps, 20.0 / 0.55, 4.0);  // the band settles over the first seconds
  EXPECT_NEAR(run(0.6), steps, 1.0);
  EXPECT_GT(run(0.0), steps + 10);  // without the cadence's bound the bumps count
}

TEST(WeinbergTest, GrowsWithTheFourthRootOfTheRange) {
  EXPECT_DOUBLE_EQ(weinberg_length_m(0.5, 16.0), 1.0);
  EXPECT_DOUBLE_EQ(weinberg_length_m(0.48, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(weinberg_length_m(0.48, -1.0), 0.0);
  EXPECT_NEAR(weinberg_length_m(0.48, 81.0), 1.44, 1e-12);
}

}  // namespace
}  // namespace pedonav::core

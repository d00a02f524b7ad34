#include "core/pipeline.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "core/simulator.h"
#include "tests/core/test_walks.h"

namespace pedonav::core {
namespace {

PipelineSettings calibrated(Mode mode) {
  PipelineSettings settings = settings_for(mode);
  settings.calibration = saleh2012_calibration();
  return settings;
}

// Bit-for-bit comparison of everything a session exposes.
void expect_identical(const Pipeline& a, const Pipeline& b) {
  ASSERT_EQ(a.steps().size(), b.steps().size());
  for (std::size_t i = 0; i < a.steps().size(); ++i) {
    EXPECT_EQ(a.steps()[i].t_ns, b.steps()[i].t_ns);
    EXPECT_EQ(a.steps()[i].heading_rad, b.steps()[i].heading_rad);
    EXPECT_EQ(a.steps()[i].position_m, b.steps()[i].position_m);
  }
  const PipelineSummary sa = a.summary();
  const PipelineSummary sb = b.summary();
  EXPECT_EQ(sa.position_m, sb.position_m);
  EXPECT_EQ(sa.heading_rad, sb.heading_rad);
  EXPECT_EQ(sa.ins.position_m, sb.ins.position_m);
  EXPECT_EQ(sa.ins.velocity_mps, sb.ins.velocity_mps);
  EXPECT_EQ(sa.distance_m, sb.distance_m);
  EXPECT_EQ(sa.duration_s, sb.duration_s);
}

class PipelineBatchTest : public ::testing::TestWithParam<Mode> {};

TEST_P(PipelineBatchTest, RandomBatchSizesGiveBitIdenticalResults) {
  const std::vector<Sample> samples = interleaved(simulate_walk(corridor_scenario()));
  Pipeline whole(calibrated(GetParam()));
  whole.add(samples);
  whole.finish();

  Pipeline batched(calibrated(GetParam()));
  std::mt19937_64 rng(42);
  std::uniform_int_distribution<std::size_t> batch_size(1, 400);
  for (std::size_t begin = 0; begin < samples.size();) {
    const std::size_t end = std::min(samples.size(), begin + batch_size(rng));
    batched.add(std::span<const Sample>(samples).subspan(begin, end - begin));
    begin = end;
  }
  batched.finish();
  expect_identical(whole, batched);
  EXPECT_GT(whole.steps().size(), 80u);
}

TEST_P(PipelineBatchTest, BatchesListingOneSensorAfterTheOtherGiveTheSameResult) {
  // A phone's one-second batch typically holds all accelerometer samples, then all gyroscope ones.
  const SimulatedWalk walk = simulate_walk(corridor_scenario());
  Pipeline ordered(calibrated(GetParam()));
  ordered.add(interleaved(walk));
  ordered.finish();

  Pipeline per_sensor(calibrated(GetParam()));
  std::size_t a = 0;
  std::size_t g = 0;
  for (std::int64_t batch_end_ns = 1'000'000'000;
       a < walk.accelerometer.size() || g < walk.gyroscope.size(); batch_end_ns += 1'000'000'000) {
    for (; a < walk.accelerometer.size() && walk.accelerometer[a].t_ns < batch_end_ns; ++a) {
      per_sensor.add(walk.accelerometer[a]);
    }
    for (; g < walk.gyroscope.size() && walk.gyroscope[g].t_ns < batch_end_ns; ++g) {
      per_sensor.add(walk.gyroscope[g]);
    }
  }
  per_sensor.finish();
  expect_identical(ordered, per_sensor);
  EXPECT_EQ(per_sensor.summary().late_samples, 0u);
}

std::string mode_test_name(const ::testing::TestParamInfo<Mode>& mode) {
  return std::string(mode_name(mode.param));
}
INSTANTIATE_TEST_SUITE_P(Modes, PipelineBatchTest, ::testing::Values(Mode::kDefault, Mode::kPaper),
                         mode_test_name);

TEST(PipelineTest, ACopyForksTheSessionExactly) {
  const std::vector<Sample> samples = interleaved(simulate_walk(corridor_scenario()));
  const std::size_t half = samples.size() / 2;
  Pipeline original(calibrated(Mode::kDefault));
  original.add(std::span<const Sample>(samples).first(half));
  Pipeline fork = original;
  original.add(std::span<const Sample>(samples).subspan(half));
  fork.add(std::span<const Sample>(samples).subspan(half));
  original.finish();
  fork.finish();
  expect_identical(original, fork);
}

// The signal observer sees every accelerometer sample the detector processed, in time order, and
// watching changes nothing; each step falls where the smoothed magnitude dropped below the level.
TEST(PipelineTest, SignalObserverSeesEachProcessedAccelerometerSampleAndChangesNothing) {
  const SimulatedWalk walk = simulate_walk(corridor_scenario());
  const std::vector<Sample> samples = interleaved(walk);
  for (const Mode mode : {Mode::kDefault, Mode::kPaper}) {
    Pipeline plain(calibrated(mode));
    Pipeline observed(calibrated(mode));
    std::vector<SignalPoint> points;
    observed.set_signal_observer([&points](const SignalPoint& point) { points.push_back(point); });
    plain.add(samples);
    observed.add(samples);
    plain.finish();
    observed.finish();
    expect_identical(plain, observed);
    ASSERT_EQ(points.size(), walk.accelerometer.size());
    for (std::size_t i = 1; i < points.size(); ++i) ASSERT_GT(points[i].t_ns, points[i - 1].t_ns);
    for (const Step& step : observed.steps()) {
      const auto at = std::find_if(points.begin(), points.end(),
                                   [&](const SignalPoint& p) { return p.t_ns == step.t_ns; });
      ASSERT_NE(at, points.end());
      EXPECT_LT(at->smoothed_mps2, at->release_mps2);
    }
  }
}

TEST(PipelineTest, CorridorWalkEndsWhereTheWalkerStopped) {
  const SimulatedWalk walk = simulate_walk(corridor_scenario());
  PipelineSettings settings = calibrated(Mode::kDefault);
  set_constant_step_length(settings, 0.75);  // the simulated walker's stride, as if calibrated
  Pipeline pipeline(settings);
  pipeline.add(interleaved(walk));
  pipeline.finish();
  const PipelineSummary summary = pipeline.summary();
  EXPECT_NEAR(static_cast<double>(summary.steps), walk.truth.steps, 1.0);
  EXPECT_NEAR(summary.position_m.y(), walk.truth.final_position_m.y(), 0.02 * 66.0);
  EXPECT_NEAR(summary.position_m.x(), walk.truth.final_position_m.x(), 2.0);
  EXPECT_TRUE(summary.heading_available);
}

TEST(PipelineTest, SquareWalkTurnsFourTimesAndComesBack) {
  const SimulatedWalk walk = simulate_walk(square_scenario());
  Pipeline pipeline(calibrated(Mode::kDefault));
  pipeline.add(interleaved(walk));
  pipeline.finish();
  const PipelineSummary summary = pipeline.summary();
  EXPECT_NEAR(static_cast<double>(summary.steps), walk.truth.steps, 1.0);
  // Three right turns: the last leg heads −90° (west).
  EXPECT_NEAR(summary.heading_rad, walk.truth.final_heading_rad - 2 * std::numbers::pi, 0.05);
  const Eigen::Vector2d end(summary.position_m.x(), summary.position_m.y());
  EXPECT_LT((end - walk.truth.final_position_m).norm(), 3.0);
  EXPECT_NEAR(summary.step_heading.max_rad - summary.step_heading.min_rad, 1.5 * std::numbers::pi,
              0.1);
}

TEST(PipelineTest, AccelerometerOnlyCountsStepsAndReportsNoHeading) {
  const SimulatedWalk walk = simulate_walk(corridor_scenario());
  PipelineSettings settings = calibrated(Mode::kDefault);
  settings.merge.expected_sensors = 1u << static_cast<unsigned>(Sensor::kAccelerometer);
  Pipeline pipeline(settings);
  pipeline.add(walk.accelerometer);
  pipeline.finish();
  const PipelineSummary summary = pipeline.summary();
  EXPECT_NEAR(static_cast<double>(summary.steps), walk.truth.steps, 1.0);
  EXPECT_FALSE(summary.heading_available);
  EXPECT_EQ(summary.streams[static_cast<std::size_t>(Sensor::kGyroscope)].samples, 0u);
}

TEST(PipelineTest, DefaultModeStepsAreAsLongAsTheirBounceSays) {
  const std::vector<Sample> samples = interleaved(simulate_walk(corridor_scenario()));
  const PipelineSettings settings = calibrated(Mode::kDefault);
  ASSERT_EQ(settings.step_length_model, StepLengthModel::kWeinberg);
  Pipeline pipeline(settings);
  pipeline.add(samples);
  pipeline.finish();
  double total_m = 0.0;
  std::int64_t previous_t_ns = -1;
  for (const Step& step : pipeline.steps()) {
    EXPECT_GT(step.t_ns, previous_t_ns) << "step " << step.index;  // the first step keeps its time
    previous_t_ns = step.t_ns;
    // A walking bounce of 1–30 m/s² peak to trough gives 0.48–1.1 m.
    EXPECT_GT(step.length_m, settings.weinberg_k);
    EXPECT_LT(step.length_m, settings.weinberg_k * std::pow(30.0, 0.25));
    total_m += step.length_m;
  }
  EXPECT_NEAR(pipeline.summary().distance_m, total_m, 1e-9);
}

TEST(PipelineTest, StepLengthScalesTheDistance) {
  const std::vector<Sample> samples = interleaved(simulate_walk(corridor_scenario()));
  PipelineSettings settings = calibrated(Mode::kDefault);
  set_constant_step_length(settings, 0.6);  // a user's own length
  Pipeline pipeline(settings);
  pipeline.add(samples);
  pipeline.finish();
  EXPECT_NEAR(pipeline.summary().distance_m, 0.6 * static_cast<double>(pipeline.steps().size()),
              1e-9);
}

TEST(PipelineTest, TrackPointsAreSpacedAndDrainedOnce) {
  const std::vector<Sample> samples = interleaved(simulate_walk(corridor_scenario()));
  Pipeline pipeline(calibrated(Mode::kDefault));
  pipeline.add(samples);
  pipeline.finish();
  const std::vector<TrackPoint> track = pipeline.take_track_points();
  // 51.7 s at one point per 0.1 s, each on an accelerometer sample (50 Hz: every 5th or 6th).
  EXPECT_NEAR(static_cast<double>(track.size()), 51.7 / 0.1, 60.0);
  for (std::size_t i = 1; i + 1 < track.size(); ++i) {  // the last one closes the recording
    ASSERT_GE(track[i].t_ns - track[i - 1].t_ns, 100'000'000);
  }
  EXPECT_EQ(track.back().position_m, pipeline.steps().back().position_m);
  EXPECT_EQ(track.back().ins_position_m, pipeline.summary().ins.position_m);
  EXPECT_TRUE(pipeline.take_track_points().empty());
}

TEST(PipelineTest, ParsesModeNames) {
  EXPECT_EQ(parse_mode("paper"), Mode::kPaper);
  EXPECT_EQ(parse_mode("default"), Mode::kDefault);
  EXPECT_FALSE(parse_mode("fast").has_value());
}

}  // namespace
}  // namespace pedonav::core

#include "core/step_detector.h"

#include <gtest/gtest.h>

#include <vector>

namespace pedonav::core {
namespace {

constexpr std::int64_t kStepNs = 20'000'000;  // 50 Hz

int count_steps(StepDetector& detector, const std::vector<double>& magnitudes) {
  int steps = 0;
  for (std::size_t i = 0; i < magnitudes.size(); ++i) {
    steps += detector.update(static_cast<std::int64_t>(i) * kStepNs, magnitudes[i]) ? 1 : 0;
  }
  return steps;
}

TEST(StepDetectorTest, CountsEachFallThroughTheThreshold) {
  StepDetector detector({.threshold_mps2 = 10.8, .min_interval_s = 0.0});
  const std::vector<double> magnitudes = {9.8, 11.5, 12.0, 10.0, 9.0, 11.0, 10.5, 9.8, 12.0, 8.0};
  EXPECT_EQ(count_steps(detector, magnitudes), 3);
  EXPECT_EQ(detector.state().steps, 3u);
}

TEST(StepDetectorTest, RuleIsStrictOnBothSides) {
  // a(i−1) > T and a(i) < T: touching the threshold is neither above nor below it.
  StepDetector detector({.threshold_mps2 = 10.8, .min_interval_s = 0.0});
  EXPECT_EQ(count_steps(detector, {11.0, 10.8, 10.0, 10.8, 11.0, 10.8}), 0);
  EXPECT_EQ(count_steps(detector, {11.0, 10.79}), 1);
}

TEST(StepDetectorTest, IgnoresCrossingsInsideTheMinimumInterval) {
  // Noise around T makes two crossings 40 ms apart: the paper's rule counts both.
  const std::vector<double> chatter = {12.0, 10.7, 10.9, 10.6, 9.0, 9.0, 9.0, 9.0, 9.0,  9.0,
                                       9.0,  9.0,  9.0,  9.0,  9.0, 9.0, 9.0, 9.0, 12.0, 9.0};
  StepDetector paper({.threshold_mps2 = 10.8, .min_interval_s = 0.0});
  StepDetector spaced({.threshold_mps2 = 10.8, .min_interval_s = 0.3});
  EXPECT_EQ(count_steps(paper, chatter), 3);
  EXPECT_EQ(count_steps(spaced, chatter), 2);  // the second step is 0.36 s after the first
  EXPECT_EQ(spaced.state().rejected, 1u);
}

TEST(StepDetectorTest, RemembersWhenTheLastStepHappened) {
  StepDetector detector;
  count_steps(detector, {12.0, 9.0});
  EXPECT_EQ(detector.state().last_step_t_ns, kStepNs);
}

}  // namespace
}  // namespace pedonav::core

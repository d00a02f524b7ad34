#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "eval/eval_report.h"
#include "eval/fixes_baseline.h"
#include "eval/fixes_evaluation.h"
#include "eval/fixes_protocol.h"

namespace pedonav::eval {
namespace {

constexpr std::int64_t kStepNs = 600'000'000;

// An L-shaped walk of 60 steps of 0.7 m, and its dead reckoning: lengths divided by `scale`,
// headings turned by −bias_rad, in a frame starting at the origin. A reference position every 5
// steps, in a frame whose origin is elsewhere.
struct Walk {
  std::vector<core::Step> steps;
  std::vector<formats::ReferencePosition> reference;
};

Walk l_walk(double scale, double bias_rad, double bend_rad_per_step = 0.0) {
  Walk walk;
  Eigen::Vector2d truth_m(30.0, 10.0);
  Eigen::Vector2d dead_reckoning_m = Eigen::Vector2d::Zero();
  double heading_rad = 0.0;
  for (std::size_t i = 0; i < 60; ++i) {
    if (i == 30) heading_rad += M_PI / 2.0;
    truth_m += 0.7 * Eigen::Vector2d(std::sin(heading_rad), std::cos(heading_rad));
    const double measured_rad = heading_rad - bias_rad + bend_rad_per_step * static_cast<double>(i);
    dead_reckoning_m +=
        0.7 / scale * Eigen::Vector2d(std::sin(measured_rad), std::cos(measured_rad));
    const std::int64_t t_ns = static_cast<std::int64_t>(i + 1) * kStepNs;
    walk.steps.push_back({t_ns, i, 0.7 / scale, measured_rad, dead_reckoning_m});
    if (i % 5 == 4) {
      formats::ReferencePosition point;
      point.t_ns = t_ns;
      point.position_m = truth_m;
      walk.reference.push_back(point);
    }
  }
  return walk;
}

TEST(FixProtocolTest, ParsesTheProtocolsAndOptions) {
  const FixProtocol every = parse_fix_protocol("every=3,noise=1.5,outliers=0.1,seed=9");
  EXPECT_EQ(every.given, GivenFixes::kEvery);
  EXPECT_EQ(every.every, 3u);
  EXPECT_EQ(every.noise_m, 1.5);
  EXPECT_EQ(every.outlier_fraction, 0.1);
  EXPECT_EQ(every.seed, 9u);
  EXPECT_EQ(every.text, "every=3,noise=1.5,outliers=0.1,seed=9");
  EXPECT_EQ(parse_fix_protocol("ends").given, GivenFixes::kEnds);
  EXPECT_EQ(parse_fix_protocol("first,noise=2").given, GivenFixes::kFirst);
  for (const char* bad : {"", "every=0", "every=1.5", "every=x", "noise=1", "ends,color=red",
                          "every=2,outliers=1.5", "every=2,noise=-1", "last"}) {
    EXPECT_THROW(parse_fix_protocol(bad), std::invalid_argument) << bad;
  }
}

TEST(FixProtocolTest, GivesEveryKthTheEndsOrTheFirst) {
  EXPECT_EQ(given_fixes(parse_fix_protocol("every=3"), 7),
            (std::vector<bool>{true, false, false, true, false, false, true}));
  EXPECT_EQ(given_fixes(parse_fix_protocol("ends"), 4),
            (std::vector<bool>{true, false, false, true}));
  EXPECT_EQ(given_fixes(parse_fix_protocol("first"), 3), (std::vector<bool>{true, false, false}));
}

TEST(FixProtocolTest, NoiseAndOutliersAreSeededByRecording) {
  const Walk walk = l_walk(1.0, 0.0);
  const std::vector<bool> all(walk.reference.size(), true);
  const FixProtocol exact = parse_fix_protocol("every=1");
  const std::vector<core::Fix> fixes = make_fixes(exact, walk.reference, all, "a");
  ASSERT_EQ(fixes.size(), walk.reference.size());
  EXPECT_EQ(fixes[3].position_m, walk.reference[3].position_m);
  EXPECT_NEAR(fixes[3].accuracy_m, 1.515 * exact.reference_sigma_m, 1e-12);

  const FixProtocol noisy = parse_fix_protocol("every=1,noise=2");
  const std::vector<core::Fix> a = make_fixes(noisy, walk.reference, all, "a");
  const std::vector<core::Fix> again = make_fixes(noisy, walk.reference, all, "a");
  const std::vector<core::Fix> b = make_fixes(noisy, walk.reference, all, "b");
  EXPECT_EQ(a[5].position_m, again[5].position_m);
  EXPECT_NE(a[5].position_m, b[5].position_m);
  EXPECT_NEAR(a[5].accuracy_m, 1.515 * std::hypot(2.0, noisy.reference_sigma_m), 1e-12);

  const std::vector<core::Fix> moved =
      make_fixes(parse_fix_protocol("every=1,outliers=1"), walk.reference, all, "a");
  for (std::size_t i = 0; i < moved.size(); ++i) {
    const double distance_m = (moved[i].position_m - walk.reference[i].position_m).norm();
    EXPECT_GE(distance_m, 15.0);
    EXPECT_LE(distance_m, 30.0);
  }
}

TEST(FixesEvaluationTest, ScoresTheHeldOutPointsOfEveryTrackAndBaseline) {
  // Dead reckoning 10 % long and turned by 1 rad, slowly bending: the estimator learns the scale
  // and bias and beats interpolation (at the corner) and the dead reckoning placed at the first
  // fix.
  const Walk walk = l_walk(0.9, 1.0, 0.004);
  const FixesResult result =
      evaluate_fixes(walk.steps, walk.reference, parse_fix_protocol("every=2"), "l", {});
  EXPECT_EQ(result.given, 6u);
  EXPECT_EQ(result.held_out, 6u);
  EXPECT_EQ(result.used, 6u);
  EXPECT_EQ(result.rejected, 0u);
  ASSERT_EQ(result.smoothed_m.size(), 6u);
  EXPECT_EQ(result.interpolation_m.size(), 6u);
  EXPECT_EQ(result.dead_reckoning_m.size(), 6u);
  EXPECT_EQ(result.rubber_band_m.size(), 6u);
  EXPECT_EQ(result.filtered_m.size() + result.unplaced_filtered, 6u);
  EXPECT_EQ(result.unplaced_filtered, 1u);  // the point between the first two fixes
  const FixesSummary summary = summarize_fixes({&result});
  EXPECT_LT(summary.smoothed.max, 0.5);
  EXPECT_LT(summary.smoothed.max, summary.interpolation.max);  // it cuts the corner
  EXPECT_LT(summary.smoothed.median, summary.dead_reckoning.median);
  EXPECT_TRUE(result.estimate.calibrated);
  EXPECT_NEAR(result.estimate.step_scale, 0.9, 0.05);
  EXPECT_TRUE(result.estimate.smoothed.empty());  // the tracks are not kept
}

TEST(FixesEvaluationTest, TheRubberBandIsExactOnAScaledAndTurnedTrack) {
  const Walk walk = l_walk(1.25, -0.7);
  const FixesResult result =
      evaluate_fixes(walk.steps, walk.reference, parse_fix_protocol("every=3"), "l", {});
  ASSERT_EQ(result.rubber_band_m.size(), 8u);
  for (const double error_m : result.rubber_band_m) EXPECT_LT(error_m, 1e-6);
  for (const double error_m : result.dead_reckoning_m) EXPECT_GT(error_m, 0.1);  // not scaled
}

TEST(FixesEvaluationTest, OneFixPlacesNothingButTheDeadReckoningBaseline) {
  const Walk walk = l_walk(1.0, 0.3);
  const FixesResult result =
      evaluate_fixes(walk.steps, walk.reference, parse_fix_protocol("first"), "l", {});
  EXPECT_EQ(result.held_out, 11u);
  EXPECT_TRUE(result.smoothed_m.empty());
  EXPECT_EQ(result.unplaced_filtered, 11u);
  EXPECT_TRUE(result.rubber_band_m.empty());
  ASSERT_EQ(result.dead_reckoning_m.size(), 11u);
  for (const double error_m : result.dead_reckoning_m) EXPECT_LT(error_m, 1e-9);
}

TEST(FixesBaselineTest, AWorseRecordingOrMedianIsARegression) {
  std::vector<RecordingResult> before(3);
  for (std::size_t i = 0; i < before.size(); ++i) {
    before[i].id = "r" + std::to_string(i);
    FixesResult fixes;
    fixes.smoothed_m = {0.5, 1.0 + 0.1 * static_cast<double>(i)};
    fixes.filtered_m = {1.0};
    before[i].fixes = fixes;
  }
  const auto summary_of = [](const std::vector<RecordingResult>& results) {
    std::vector<const RecordingResult*> all;
    for (const RecordingResult& r : results) all.push_back(&r);
    return summarize_fixes(fixes_of(all));
  };
  const nlohmann::json recorded = fixes_baseline_entry(summary_of(before), before);
  EXPECT_TRUE(fixes_regressions(summary_of(before), before, recorded).empty());

  std::vector<RecordingResult> after = before;
  after[1].fixes->smoothed_m = {0.5, 1.4};  // mean 0.95 > 0.8 + 0.1
  const std::vector<std::string> worse = fixes_regressions(summary_of(after), after, recorded);
  ASSERT_FALSE(worse.empty());
  EXPECT_NE(worse.back().find("recording r1: mean held-out error 0.95 m > recorded 0.80 m"),
            std::string::npos)
      << worse.back();

  after = before;
  after.pop_back();
  const std::vector<std::string> missing = fixes_regressions(summary_of(after), after, recorded);
  EXPECT_NE(missing.back().find("recording r2: held-out error no longer measured"),
            std::string::npos);

  nlohmann::json broken = recorded;
  broken.erase("held_out_error_m_filtered");
  EXPECT_THROW(fixes_regressions(summary_of(before), before, broken), std::invalid_argument);
}

}  // namespace
}  // namespace pedonav::eval

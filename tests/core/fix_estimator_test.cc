#include "core/fix_estimator.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

namespace pedonav::core {
namespace {

constexpr std::int64_t kStepNs = 550'000'000;

// A walk at the step level with known truth: the walker's steps (length, heading) and what dead
// reckoning made of them, each length divided by `scale` and each heading off by −`bias_rad`, plus
// seeded white heading noise. Fixes of the true position every `fix_every` steps.
struct SyntheticWalk {
  std::vector<Step> dead_reckoning;
  std::vector<Eigen::Vector2d> truth_m;  // after each step
  std::vector<Fix> fixes;
};

SyntheticWalk synthetic_walk(double scale, double bias_rad, std::size_t fix_every,
                             double fix_noise_m = 0.3, std::uint64_t seed = 7) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  SyntheticWalk walk;
  Eigen::Vector2d truth_m(12.0, -4.0);
  Eigen::Vector2d dead_reckoning_m = Eigen::Vector2d::Zero();
  double heading_rad = 0.3;
  for (std::size_t i = 0; i < 160; ++i) {
    if (i % 40 == 20) heading_rad += std::numbers::pi / 2.0;  // right turns: a rectangle-ish loop
    const double length_m = 0.7 + 0.05 * std::sin(0.3 * static_cast<double>(i));
    truth_m += length_m * Eigen::Vector2d(std::sin(heading_rad), std::cos(heading_rad));
    const double measured_rad = heading_rad - bias_rad + 0.02 * noise(rng);
    const double measured_m = length_m / scale;
    dead_reckoning_m +=
        measured_m * Eigen::Vector2d(std::sin(measured_rad), std::cos(measured_rad));
    const std::int64_t t_ns = static_cast<std::int64_t>(i + 1) * kStepNs;
    walk.dead_reckoning.push_back({t_ns, i, measured_m, measured_rad, dead_reckoning_m});
    walk.truth_m.push_back(truth_m);
    if (i % fix_every == fix_every - 1) {
      walk.fixes.push_back(
          {.t_ns = t_ns,
           .position_m = truth_m + fix_noise_m * Eigen::Vector2d(noise(rng), noise(rng)),
           .accuracy_m = 1.515 * fix_noise_m,
           .source = FixSource::kBle});
    }
  }
  return walk;
}

// Mean distance to the truth after each step over the steps from `from` on.
double mean_error_m(const std::vector<EstimatedPoint>& track, const SyntheticWalk& walk,
                    std::size_t from = 0) {
  double sum = 0.0;
  for (std::size_t i = from; i < walk.truth_m.size(); ++i) {
    sum += (track[i + 1].position_m - walk.truth_m[i]).norm();
  }
  return sum / static_cast<double>(walk.truth_m.size() - from);
}

TEST(FixEstimatorTest, WithoutFixesBothTracksAreTheDeadReckoningExactly) {
  const SyntheticWalk walk = synthetic_walk(1.2, 0.5, 1000);
  ASSERT_TRUE(walk.fixes.empty());
  const TrackEstimate estimate = estimate_track(walk.dead_reckoning, {});
  ASSERT_EQ(estimate.smoothed.size(), walk.dead_reckoning.size() + 1);
  ASSERT_EQ(estimate.filtered.size(), walk.dead_reckoning.size() + 1);
  EXPECT_EQ(estimate.smoothed[0].position_m, Eigen::Vector2d::Zero());
  for (std::size_t i = 0; i < walk.dead_reckoning.size(); ++i) {
    EXPECT_EQ(estimate.smoothed[i + 1].position_m, walk.dead_reckoning[i].position_m);
    EXPECT_EQ(estimate.filtered[i + 1].position_m, walk.dead_reckoning[i].position_m);
    EXPECT_FALSE(estimate.smoothed[i + 1].placed);
    EXPECT_EQ(estimate.smoothed[i + 1].t_ns, walk.dead_reckoning[i].t_ns);
  }
  EXPECT_FALSE(estimate.calibrated);
  EXPECT_EQ(estimate.step_scale, 1.0);
}

TEST(FixEstimatorTest, RecoversTheStepScaleAndHeadingBias) {
  const SyntheticWalk walk = synthetic_walk(1.15, 0.8, 20);
  const TrackEstimate estimate = estimate_track(walk.dead_reckoning, walk.fixes);
  ASSERT_TRUE(estimate.calibrated);
  EXPECT_NEAR(estimate.step_scale, 1.15, 0.03);
  EXPECT_NEAR(estimate.heading_bias_rad, 0.8, 0.03);
  EXPECT_GT(estimate.step_scale_sigma, 0.0);
  EXPECT_LT(estimate.step_scale_sigma, 0.05);
  EXPECT_GT(estimate.heading_bias_sigma_rad, 0.0);
  EXPECT_LT(estimate.heading_bias_sigma_rad, 0.1);
  for (const FixOutcome& outcome : estimate.smoothed_fixes) EXPECT_TRUE(outcome.used);
  // Placed everywhere by the smoother, within a metre of the truth on average; the causal track
  // after its second fix also, and the smoother better than it.
  for (const EstimatedPoint& point : estimate.smoothed) EXPECT_TRUE(point.placed);
  const double smoothed_m = mean_error_m(estimate.smoothed, walk);
  const double filtered_m = mean_error_m(estimate.filtered, walk, 40);
  EXPECT_LT(smoothed_m, 0.6);
  EXPECT_LT(filtered_m, 1.2);
  EXPECT_LT(smoothed_m, mean_error_m(estimate.smoothed, walk, 40) + 0.3);
  EXPECT_LT(mean_error_m(estimate.smoothed, walk, 40), filtered_m);
  EXPECT_FALSE(estimate.filtered[30].placed);  // before the second fix (step 39)
  EXPECT_TRUE(estimate.filtered[41].placed);
}

TEST(FixEstimatorTest, UncertaintyShrinksAtAFixAndGrowsBetween) {
  const SyntheticWalk walk = synthetic_walk(1.0, 0.2, 20);
  const TrackEstimate estimate = estimate_track(walk.dead_reckoning, walk.fixes);
  // Record j is after step j − 1; fixes at steps 19, 39, 59, … are at records 20, 40, 60, ….
  EXPECT_LT(estimate.smoothed[60].sigma_m(), estimate.smoothed[70].sigma_m());
  EXPECT_LT(estimate.smoothed[80].sigma_m(), estimate.smoothed[70].sigma_m());
  EXPECT_LT(estimate.smoothed[60].sigma_m(), 0.5);
  EXPECT_LT(estimate.filtered[70].sigma_m(), estimate.filtered[79].sigma_m());
}

TEST(FixEstimatorTest, FilteredPointsDoNotChangeWhenALaterFixArrivesSmoothedOnesDo) {
  const SyntheticWalk walk = synthetic_walk(1.1, 0.4, 20);
  std::vector<Fix> early(walk.fixes.begin(), walk.fixes.begin() + 4);  // up to step 79
  const TrackEstimate before = estimate_track(walk.dead_reckoning, early);
  early.push_back(walk.fixes[4]);  // step 99
  const TrackEstimate after = estimate_track(walk.dead_reckoning, early);
  const std::int64_t fix_t_ns = walk.fixes[4].t_ns;
  std::size_t compared = 0;
  for (std::size_t j = 0; j < before.filtered.size() && before.filtered[j].t_ns < fix_t_ns; ++j) {
    EXPECT_EQ(before.filtered[j].position_m, after.filtered[j].position_m) << "record " << j;
    EXPECT_EQ(before.filtered[j].covariance_m2, after.filtered[j].covariance_m2);
    ++compared;
  }
  EXPECT_EQ(compared, 100u);
  EXPECT_GT((before.smoothed[90].position_m - after.smoothed[90].position_m).norm(), 1e-3);
  EXPECT_NE(before.filtered[100].position_m, after.filtered[100].position_m);
}

TEST(FixEstimatorTest, StreamingGivesTheBatchFilteredTrackBitForBit) {
  const SyntheticWalk walk = synthetic_walk(0.9, -1.0, 15);
  const TrackEstimate batch = estimate_track(walk.dead_reckoning, walk.fixes);
  FixFilter filter;
  std::size_t next = 0;
  for (const Step& step : walk.dead_reckoning) {
    for (; next < walk.fixes.size() && walk.fixes[next].t_ns <= step.t_ns; ++next) {
      filter.add_fix(walk.fixes[next]);
    }
    filter.add_step(step);
    // Every point served so far is the batch's.
    const EstimatedPoint& latest = filter.served().back();
    const EstimatedPoint& same = batch.filtered[filter.served().size() - 1];
    ASSERT_EQ(latest.position_m, same.position_m);
    ASSERT_EQ(latest.covariance_m2, same.covariance_m2);
  }
  filter.finish();
  ASSERT_EQ(filter.served().size(), batch.filtered.size());
  EXPECT_EQ(filter.served().back().position_m, batch.filtered.back().position_m);
  const TrackEstimate again = estimate_track(walk.dead_reckoning, walk.fixes);
  for (std::size_t j = 0; j < batch.smoothed.size(); ++j) {
    ASSERT_EQ(batch.smoothed[j].position_m, again.smoothed[j].position_m);
  }
}

TEST(FixEstimatorTest, AnOutlierFixIsRejectedAndReported) {
  SyntheticWalk walk = synthetic_walk(1.1, 0.4, 20);
  walk.fixes[4].position_m += Eigen::Vector2d(18.0, -12.0);
  const TrackEstimate estimate = estimate_track(walk.dead_reckoning, walk.fixes);
  for (std::size_t i = 0; i < walk.fixes.size(); ++i) {
    EXPECT_EQ(estimate.filtered_fixes[i].used, i != 4) << "fix " << i;
    EXPECT_EQ(estimate.smoothed_fixes[i].used, i != 4) << "fix " << i;
  }
  EXPECT_GT(estimate.filtered_fixes[4].chi2, FixFilterSettings{}.gate_chi2);
  EXPECT_GT(estimate.filtered_fixes[4].innovation_m.norm(), 15.0);
  EXPECT_LT(mean_error_m(estimate.smoothed, walk), 0.6);
}

TEST(FixEstimatorTest, AWrongFirstFixDoesNotStartTheFilter) {
  SyntheticWalk walk = synthetic_walk(1.0, 2.0, 20);
  walk.fixes[0].position_m += Eigen::Vector2d(-20.0, 5.0);
  const TrackEstimate estimate = estimate_track(walk.dead_reckoning, walk.fixes);
  EXPECT_FALSE(estimate.smoothed_fixes[0].used);
  for (std::size_t i = 1; i < walk.fixes.size(); ++i) EXPECT_TRUE(estimate.smoothed_fixes[i].used);
  EXPECT_NEAR(estimate.heading_bias_rad, 2.0, 0.05);
  EXPECT_LT(mean_error_m(estimate.smoothed, walk), 0.8);
}

TEST(FixEstimatorTest, AfterASuddenHeadingErrorAgreeingFixesRestartTheFilter) {
  // From step 80 on, dead reckoning turns 1 rad away (the phone turned in the hand): the next
  // fix is refused, the one after agrees with it, and the filter starts again from the two.
  SyntheticWalk walk = synthetic_walk(1.0, 0.3, 10, 0.2);
  const Eigen::Vector2d pivot_m = walk.dead_reckoning[79].position_m;
  const Eigen::Rotation2Dd turn(-1.0);  // headings are clockwise from +y: a left turn of 1 rad
  for (std::size_t i = 80; i < walk.dead_reckoning.size(); ++i) {
    Step& step = walk.dead_reckoning[i];
    step.heading_rad -= 1.0;
    step.position_m = pivot_m + turn.inverse() * (step.position_m - pivot_m);
  }
  const TrackEstimate estimate = estimate_track(walk.dead_reckoning, walk.fixes);
  const FixOutcome& refused = estimate.filtered_fixes[8];  // step 89, the first after the turn
  EXPECT_TRUE(refused.tested);
  EXPECT_GT(refused.chi2, FixFilterSettings{}.gate_chi2);
  for (std::size_t k = 9; k < walk.fixes.size(); ++k) {
    EXPECT_TRUE(estimate.filtered_fixes[k].used) << "fix " << k;
  }
  EXPECT_TRUE(estimate.smoothed_fixes[8].used);  // tested again against the smoothed track
  EXPECT_NEAR(estimate.heading_bias_rad, 1.3, 0.05);
  EXPECT_LT(mean_error_m(estimate.filtered, walk, 110), 0.6);
}

TEST(FixEstimatorTest, AFixInsideAStepIsMatchedToTheWalkerThere) {
  // One fix halfway through each tenth step: matched to the middle of the step, the track is as
  // good as with fixes at detections.
  SyntheticWalk walk = synthetic_walk(1.0, 0.0, 10, 0.05);
  for (std::size_t k = 0; k < walk.fixes.size(); ++k) {
    const std::size_t i = 10 * k + 9;  // the step of the fix
    walk.fixes[k].t_ns -= kStepNs / 2;
    walk.fixes[k].position_m = 0.5 * (walk.truth_m[i] + walk.truth_m[i - 1]);
  }
  const TrackEstimate estimate = estimate_track(walk.dead_reckoning, walk.fixes);
  for (std::size_t k = 0; k < walk.fixes.size(); ++k) {
    const auto at = position_at(estimate.smoothed, walk.fixes[k].t_ns);
    ASSERT_TRUE(at.has_value());
    EXPECT_LT((*at - walk.fixes[k].position_m).norm(), 0.15) << "fix " << k;
    EXPECT_NEAR(estimate.smoothed_fixes[k].step_fraction, 0.5, 1e-9);
  }
}

TEST(FixEstimatorTest, PositionAtInterpolatesOverTheStepAndNeedsPlacedEnds) {
  std::vector<EstimatedPoint> track(3);
  track[0] = {.t_ns = 0, .position_m = {0.0, 0.0}, .placed = false};
  track[1] = {.t_ns = 500'000'000, .position_m = {0.0, 1.0}, .placed = true};
  track[2] = {.t_ns = 3'000'000'000, .position_m = {2.0, 1.0}, .placed = true};
  EXPECT_FALSE(position_at(track, 200'000'000).has_value());
  EXPECT_EQ(*position_at(track, 1'000'000'000), Eigen::Vector2d(0.0, 1.0));  // still until 2 s
  EXPECT_TRUE(position_at(track, 2'500'000'000)->isApprox(Eigen::Vector2d(1.0, 1.0)));
  EXPECT_EQ(*position_at(track, 9'000'000'000), Eigen::Vector2d(2.0, 1.0));
}

TEST(FixEstimatorTest, FixSourcesHaveNames) {
  for (const FixSource source : {FixSource::kBle, FixSource::kWifi, FixSource::kQr,
                                 FixSource::kGnss, FixSource::kManual, FixSource::kOther}) {
    EXPECT_EQ(parse_fix_source(fix_source_name(source)), source);
  }
  EXPECT_FALSE(parse_fix_source("lidar").has_value());
}

}  // namespace
}  // namespace pedonav::core

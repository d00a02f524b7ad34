#include "eval/evaluation.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <vector>

namespace pedonav::eval {
namespace {

constexpr std::int64_t kS = 1'000'000'000;

TEST(EvaluationTest, StatisticsInterpolateBetweenOrderStatistics) {
  const Statistics stats = statistics({4.0, 1.0, 3.0, 2.0, 10.0});
  EXPECT_EQ(stats.n, 5U);
  EXPECT_DOUBLE_EQ(stats.median, 3.0);
  EXPECT_DOUBLE_EQ(stats.p90, 4.0 + 0.6 * 6.0);  // rank 3.6 between 4 and 10
  EXPECT_DOUBLE_EQ(stats.max, 10.0);
  EXPECT_DOUBLE_EQ(statistics({1.0, 2.0}).median, 1.5);
  EXPECT_DOUBLE_EQ(statistics({7.0}).p90, 7.0);
  EXPECT_EQ(statistics({}).n, 0U);
}

std::vector<core::Step> straight_steps(int count, double interval_s, double length_m,
                                       double heading_rad = 0.0) {
  std::vector<core::Step> steps;
  Eigen::Vector2d position = Eigen::Vector2d::Zero();
  for (int i = 0; i < count; ++i) {
    position += length_m * Eigen::Vector2d(std::sin(heading_rad), std::cos(heading_rad));
    steps.push_back({static_cast<std::int64_t>((i + 1) * interval_s * kS),
                     static_cast<std::uint64_t>(i), length_m, heading_rad, position});
  }
  return steps;
}

TEST(EvaluationTest, PositionMovesDuringEachStepAndHoldsDuringAStop) {
  std::vector<core::Step> steps = straight_steps(2, 0.5, 0.75);  // at 0.5 s and 1.0 s
  core::Step after_stop = steps.back();
  after_stop.t_ns = 10 * kS;
  after_stop.position_m.y() = 2.25;
  steps.push_back(after_stop);
  EXPECT_EQ(position_at(steps, 0), Eigen::Vector2d::Zero());
  EXPECT_NEAR(position_at(steps, kS / 4).y(), 0.375, 1e-12);  // half-way through the first step
  EXPECT_NEAR(position_at(steps, 3 * kS / 4).y(), 1.125, 1e-12);
  EXPECT_NEAR(position_at(steps, 5 * kS).y(), 1.5, 1e-12) << "standing still after step 2";
  EXPECT_NEAR(position_at(steps, 9 * kS + kS / 2).y(), 1.875, 1e-12) << "at most 1 s per step";
  EXPECT_NEAR(position_at(steps, 20 * kS).y(), 2.25, 1e-12);
  EXPECT_EQ(position_at({}, kS), Eigen::Vector2d::Zero());
}

TEST(EvaluationTest, AlignmentMatchesAnIndependentRigidTransform) {
  const Eigen::Rotation2Dd rotation(0.7);
  const Eigen::Vector2d translation(190.0, 196.0);
  const std::vector<Eigen::Vector2d> track = {{0.0, 0.0}, {0.0, 10.0}, {3.0, 14.0}};
  std::vector<Eigen::Vector2d> reference;
  for (const Eigen::Vector2d& p : track) reference.push_back(rotation * p + translation);
  const std::optional<Alignment> alignment = align_start(track, reference);
  ASSERT_TRUE(alignment.has_value());
  EXPECT_EQ(alignment->heading_segment, 1U);
  for (std::size_t i = 0; i < track.size(); ++i) {
    EXPECT_LT((alignment->apply(track[i]) - reference[i]).norm(), 1e-9) << i;
  }
  EXPECT_LT((alignment->rotation - rotation.toRotationMatrix()).norm(), 1e-12);
}

TEST(EvaluationTest, AlignmentSkipsSegmentsTooShortToGiveADirection) {
  const std::vector<Eigen::Vector2d> track = {{0.0, 0.0}, {0.0, 0.2}, {0.0, 10.0}};
  const std::vector<Eigen::Vector2d> reference = {{5.0, 5.0}, {6.0, 5.0}, {15.0, 5.0}};
  const std::optional<Alignment> alignment = align_start(track, reference);
  ASSERT_TRUE(alignment.has_value());
  EXPECT_EQ(alignment->heading_segment, 2U);
  EXPECT_LT((alignment->apply(track[2]) - reference[2]).norm(), 1e-9);
  EXPECT_FALSE(align_start({{0, 0}, {0, 0.5}}, {{0, 0}, {9, 9}}).has_value());
  EXPECT_FALSE(align_start({{0, 0}}, {{0, 0}}).has_value());
}

TEST(EvaluationTest, ReferenceErrorsAfterAlignmentMeasureScaleAndHeadingErrors) {
  // 20 steps north at 0.5 s; the reference walks east, 8 % farther: after alignment the error at
  // each point is 8 % of the distance from the start.
  const std::vector<core::Step> steps = straight_steps(20, 0.5, 0.75);
  std::vector<formats::ReferencePosition> reference;
  for (int k = 0; k <= 2; ++k) {
    const std::int64_t t_ns = k * 5 * kS;
    const double walked_m = k * 10 * 0.75;  // steps up to t, each moves over its 0.5 s
    reference.push_back({t_ns, Eigen::Vector2d(100.0 + 1.08 * walked_m, 50.0), {}, {}});
  }
  const std::optional<ReferenceErrors> errors = reference_errors(steps, reference);
  ASSERT_TRUE(errors.has_value());
  ASSERT_EQ(errors->errors_m.size(), 3U);
  EXPECT_NEAR(errors->errors_m[0], 0.0, 1e-9);
  EXPECT_NEAR(errors->errors_m[1], 0.08 * 7.5, 1e-9);
  EXPECT_NEAR(errors->errors_m[2], 0.08 * 15.0, 1e-9);
  EXPECT_NEAR(errors->mean_m, 0.08 * 11.25, 1e-9);
  EXPECT_NEAR(errors->max_m, 1.2, 1e-9);
  EXPECT_NEAR(path_length_m(reference), 1.08 * 15.0, 1e-9);
}

}  // namespace
}  // namespace pedonav::eval

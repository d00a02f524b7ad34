#include "core/calibration.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "core/calibration_estimation.h"
#include "core/ins.h"

namespace pedonav::core {
namespace {

constexpr double kG = kStandardGravityMps2;

TEST(CalibrationTest, ApplyInvertsDistort) {
  const Calibration calibration = saleh2012_calibration();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> value(-20.0, 20.0);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d truth(value(rng), value(rng), value(rng));
    const Eigen::Vector3d raw = distort(calibration.accelerometer, truth);
    EXPECT_LT((apply(calibration.accelerometer, raw) - truth).norm(), 1e-12);
    EXPECT_GT((raw - truth).norm(), 1e-3);  // the preset does change readings
  }
}

TEST(CalibrationTest, ApplyFollowsThePapersFormula) {
  const Calibration calibration = saleh2012_calibration();
  const Eigen::Vector3d raw(1.0, 2.0, 9.0);
  const Eigen::Vector3d expected((1.0 - 0.29685) / 0.975, (2.0 + 0.3553) / 0.985,
                                 (9.0 + 0.02) / 0.9367);
  EXPECT_LT((apply(calibration.accelerometer, raw) - expected).norm(), 1e-12);
}

TEST(CalibrationTest, IsValidRejectsZeroOrNonFiniteScale) {
  AxisCalibration axis;
  EXPECT_TRUE(is_valid(axis));
  axis.scale.y() = 0.0;
  EXPECT_FALSE(is_valid(axis));
  axis.scale.y() = 1.0;
  axis.bias.z() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(is_valid(axis));
}

std::vector<Sample> still_then_shaking_then_still(std::mt19937_64& rng) {
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<Sample> samples;
  const auto add = [&](double from_s, double to_s, double shake_mps2) {
    for (double t = from_s; t < to_s; t += 0.01) {
      const double shake = shake_mps2 * std::sin(2.0 * 3.14159 * 2.0 * t);
      samples.push_back({static_cast<std::int64_t>(std::llround(t * kNsPerS)),
                         Sensor::kAccelerometer,
                         Eigen::Vector3d(noise(rng) + shake, noise(rng), kG + noise(rng))});
    }
  };
  add(0.0, 2.0, 0.0);
  add(2.0, 4.0, 3.0);
  add(4.0, 7.0, 0.0);
  return samples;
}

TEST(CalibrationEstimationTest, FindsStillSegmentsAroundMotion) {
  std::mt19937_64 rng(3);
  const std::vector<Sample> samples = still_then_shaking_then_still(rng);
  const std::vector<StillSegment> segments = find_still_segments(samples, {});
  ASSERT_EQ(segments.size(), 2u);
  EXPECT_NEAR(ns_to_s(segments[0].start_t_ns), 0.0, 0.01);
  EXPECT_NEAR(ns_to_s(segments[0].end_t_ns), 2.0, 0.51);
  EXPECT_NEAR(ns_to_s(segments[1].start_t_ns), 4.0, 0.51);
  EXPECT_NEAR(ns_to_s(segments[1].end_t_ns), 7.0, 0.02);
  EXPECT_NEAR(segments[1].mean.z(), kG, 0.01);
}

TEST(CalibrationEstimationTest, EstimatesGyroBiasFromStillStretch) {
  const Eigen::Vector3d bias(0.00636, -0.00473, -0.00051);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0.0, 0.003);
  std::vector<Sample> gyro;
  for (int i = 0; i < 2000; ++i) {
    gyro.push_back({i * 10'000'000LL, Sensor::kGyroscope,
                    bias + Eigen::Vector3d(noise(rng), noise(rng), noise(rng))});
  }
  const std::optional<Eigen::Vector3d> estimate = estimate_gyro_bias(gyro, 0, 20 * 1'000'000'000LL);
  ASSERT_TRUE(estimate.has_value());
  // Standard error 0.003/√2000 ≈ 7e-5 rad/s; 4σ bound.
  EXPECT_LT((*estimate - bias).cwiseAbs().maxCoeff(), 3e-4);
  EXPECT_FALSE(estimate_gyro_bias(gyro, 30'000'000'000LL, 40'000'000'000LL).has_value());
}

std::vector<Eigen::Vector3d> still_means(const AxisCalibration& truth,
                                         const std::vector<Eigen::Vector3d>& up_directions,
                                         std::mt19937_64& rng) {
  std::normal_distribution<double> noise(0.0, 0.002);  // mean of a few seconds of samples
  std::vector<Eigen::Vector3d> means;
  for (const Eigen::Vector3d& up : up_directions) {
    means.push_back(distort(truth, kG * up.normalized()) +
                    Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  return means;
}

TEST(CalibrationEstimationTest, SixPositionMethodRecoversScaleAndBias) {
  const AxisCalibration truth = saleh2012_calibration().accelerometer;
  std::mt19937_64 rng(5);
  const std::vector<Eigen::Vector3d> six = {Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitX(),
                                            Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitY(),
                                            Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitZ()};
  const std::optional<AxisCalibration> estimate =
      estimate_accel_calibration(still_means(truth, six, rng), kG);
  ASSERT_TRUE(estimate.has_value());
  EXPECT_LT((estimate->scale - truth.scale).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT((estimate->bias - truth.bias).cwiseAbs().maxCoeff(), 5e-3);
}

TEST(CalibrationEstimationTest, RecoversCalibrationFromTiltedPositions) {
  // Hand-placed positions are never axis aligned: the Gauss–Newton refinement must do the work.
  const AxisCalibration truth = saleh2012_calibration().accelerometer;
  std::mt19937_64 rng(9);
  std::vector<Eigen::Vector3d> directions;
  std::uniform_real_distribution<double> tilt(-0.3, 0.3);
  for (int axis = 0; axis < 3; ++axis) {
    for (const double sign : {1.0, -1.0}) {
      for (int repeat = 0; repeat < 2; ++repeat) {
        Eigen::Vector3d up = Eigen::Vector3d::Zero();
        up(axis) = sign;
        directions.push_back(up + Eigen::Vector3d(tilt(rng), tilt(rng), tilt(rng)));
      }
    }
  }
  const std::optional<AxisCalibration> estimate =
      estimate_accel_calibration(still_means(truth, directions, rng), kG);
  ASSERT_TRUE(estimate.has_value());
  EXPECT_LT((estimate->scale - truth.scale).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT((estimate->bias - truth.bias).cwiseAbs().maxCoeff(), 5e-3);
}

TEST(CalibrationEstimationTest, RefusesPositionsThatDoNotSpanEveryAxis) {
  const AxisCalibration truth;
  std::mt19937_64 rng(1);
  const std::vector<Eigen::Vector3d> face_up_only(6, Eigen::Vector3d::UnitZ());
  EXPECT_FALSE(estimate_accel_calibration(still_means(truth, face_up_only, rng), kG).has_value());
  const std::vector<Eigen::Vector3d> too_few = {Eigen::Vector3d::UnitX(),
                                                -Eigen::Vector3d::UnitX()};
  EXPECT_FALSE(estimate_accel_calibration(still_means(truth, too_few, rng), kG).has_value());
}

}  // namespace
}  // namespace pedonav::core

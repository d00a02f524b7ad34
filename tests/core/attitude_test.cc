#include "core/attitude.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <random>

#include "core/sample.h"
#include "core/so3.h"

namespace pedonav::core {
namespace {

double rotation_angle_between(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

TEST(So3Test, ExpMatchesEigenAngleAxisAtEveryScale) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> direction(0.0, 1.0);
  for (const double angle : {1e-12, 1e-6, 9.9e-3, 1.01e-2, 0.3, 2.0, 3.1}) {
    for (int i = 0; i < 20; ++i) {
      const Eigen::Vector3d axis =
          Eigen::Vector3d(direction(rng), direction(rng), direction(rng)).normalized();
      const Eigen::Matrix3d expected = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
      EXPECT_LT((exp_so3(angle * axis) - expected).cwiseAbs().maxCoeff(), 1e-15 + 1e-15 * angle)
          << "angle " << angle;
    }
  }
}

TEST(So3Test, SkewIsTheCrossProduct) {
  const Eigen::Vector3d a(1.0, -2.0, 0.5);
  const Eigen::Vector3d b(0.3, 4.0, -1.0);
  EXPECT_LT((skew(a) * b - a.cross(b)).norm(), 1e-15);
}

TEST(So3Test, OrthonormalizeMatchesTheSvdPolarFactor) {
  std::mt19937_64 rng(2);
  std::normal_distribution<double> noise(0.0, 1e-7);
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1.0, 2.0, 3.0).normalized()).toRotationMatrix();
  Eigen::Matrix3d drifted = rotation;
  for (int i = 0; i < 9; ++i) drifted(i / 3, i % 3) += noise(rng);
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(drifted, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d polar = svd.matrixU() * svd.matrixV().transpose();
  const Eigen::Matrix3d corrected = orthonormalize(drifted);
  EXPECT_LT(orthonormality_error(corrected), 1e-12);  // drift ε ≈ 3e-7 becomes O(ε²)
  EXPECT_LT((corrected - polar).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(AttitudeTest, ConstantRateFor100SecondsEndsOnTheAnalyticAttitude) {
  const Eigen::Vector3d rate_radps(0.1, -0.2, 0.3);
  AttitudeEstimator attitude({.initial = InitialAttitude::kIdentity, .max_gap_s = 0.5});
  attitude.initialize(Eigen::Vector3d(0, 0, 9.8));
  constexpr std::int64_t kStepNs = 10'000'000;  // 100 Hz
  for (std::int64_t t = 0; t <= 100 * 1'000'000'000LL; t += kStepNs) attitude.update(t, rate_radps);
  const Eigen::Matrix3d expected =
      Eigen::AngleAxisd(rate_radps.norm() * 100.0, rate_radps.normalized()).toRotationMatrix();
  EXPECT_LT(rotation_angle_between(attitude.world_from_body(), expected), 1e-6);
  EXPECT_EQ(attitude.state().updates, 10'000u);
}

TEST(AttitudeTest, StaysOrthonormalAfterAMillionUpdates) {
  AttitudeEstimator attitude({.initial = InitialAttitude::kIdentity, .max_gap_s = 0.5});
  attitude.initialize(Eigen::Vector3d(0, 0, 9.8));
  std::mt19937_64 rng(3);
  std::normal_distribution<double> rate(0.0, 2.0);
  for (std::int64_t i = 0; i < 1'000'000; ++i) {
    attitude.update(i * 2'000'000LL, Eigen::Vector3d(rate(rng), rate(rng), rate(rng)));
  }
  EXPECT_LT(orthonormality_error(attitude.world_from_body()), 1e-13);
  EXPECT_NEAR(attitude.world_from_body().determinant(), 1.0, 1e-13);
}

TEST(AttitudeTest, InitialTiltFromGravityLevelsThePhoneAndPointsHeadingAlongItsTop) {
  // Phone pitched 30° (top raised) and rolled 10°: gravity must map to world +Z, heading 0.
  const Eigen::Matrix3d world_from_body = (Eigen::AngleAxisd(0.52, Eigen::Vector3d::UnitX()) *
                                           Eigen::AngleAxisd(0.17, Eigen::Vector3d::UnitY()))
                                              .toRotationMatrix();
  const Eigen::Vector3d accel_body = world_from_body.transpose() * Eigen::Vector3d(0, 0, 9.81);
  AttitudeEstimator attitude;
  attitude.initialize(accel_body);
  EXPECT_LT((attitude.world_from_body() * accel_body - Eigen::Vector3d(0, 0, 9.81)).norm(), 1e-12);
  EXPECT_NEAR(attitude.heading_rad(), 0.0, 1e-12);
  EXPECT_LT(orthonormality_error(attitude.world_from_body()), 1e-15);
}

TEST(AttitudeTest, TurningRightIncreasesHeading) {
  AttitudeEstimator attitude;
  attitude.initialize(Eigen::Vector3d(0, 0, 9.81));
  // A clockwise turn seen from above is a negative rate about the body z (up) axis.
  for (int i = 0; i <= 100; ++i) attitude.update(i * 10'000'000LL, Eigen::Vector3d(0, 0, -0.5));
  EXPECT_NEAR(attitude.heading_rad(), 0.5, 1e-9);
}

TEST(AttitudeTest, DoesNotIntegrateAcrossAGap) {
  AttitudeEstimator attitude;
  attitude.initialize(Eigen::Vector3d(0, 0, 9.81));
  attitude.update(0, Eigen::Vector3d(0, 0, -1.0));
  attitude.update(2'000'000'000LL, Eigen::Vector3d(0, 0, -1.0));  // 2 s later
  EXPECT_NEAR(attitude.heading_rad(), 0.0, 1e-15);
  EXPECT_EQ(attitude.state().gaps, 1u);
}

TEST(AttitudeTest, IgnoresRatesUntilInitialized) {
  AttitudeEstimator attitude;
  attitude.update(0, Eigen::Vector3d(0, 0, -1.0));
  attitude.update(10'000'000LL, Eigen::Vector3d(0, 0, -1.0));
  EXPECT_EQ(attitude.state().updates, 0u);
}

// Tilt of world_from_body: the angle between the world up it predicts in the body and the truth's.
double tilt_error_rad(const Eigen::Matrix3d& estimate, const Eigen::Matrix3d& truth) {
  const Eigen::Vector3d up_estimate = estimate.row(2).transpose();
  const Eigen::Vector3d up_truth = truth.row(2).transpose();
  return std::acos(std::clamp(up_estimate.dot(up_truth), -1.0, 1.0));
}

// Starts 10° off in tilt (gravity read while the phone was being tilted), then holds still for
// seconds_still at 100 Hz with a true gravity reading and no rotation.
Eigen::Matrix3d held_still_after_a_wrong_start(const AttitudeSettings& settings,
                                               double seconds_still,
                                               const Eigen::Matrix3d& truth_world_from_body,
                                               double gravity_mps2 = 9.81) {
  const Eigen::Matrix3d wrong_start =
      truth_world_from_body * Eigen::AngleAxisd(0.17, Eigen::Vector3d::UnitX()).toRotationMatrix();
  AttitudeEstimator attitude(settings);
  attitude.initialize(wrong_start.transpose() * Eigen::Vector3d(0, 0, 9.81));
  const Eigen::Vector3d accel_body =
      truth_world_from_body.transpose() * Eigen::Vector3d(0, 0, gravity_mps2);
  const int samples = static_cast<int>(seconds_still * 100.0);
  for (int i = 0; i <= samples; ++i) {
    const std::int64_t t_ns = i * 10'000'000LL;
    attitude.update(t_ns, Eigen::Vector3d::Zero());
    attitude.observe_gravity(t_ns, accel_body);
  }
  return attitude.world_from_body();
}

TEST(AttitudeTest, GravityPullsAWrongTiltBackWithItsTimeConstant) {
  const Eigen::Matrix3d truth = (Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitX()))
                                    .toRotationMatrix();
  AttitudeSettings settings;
  settings.tilt_correction_s = 2.0;
  // The error decays as e^(−t/τ) once the 1 s gravity low-pass has settled: after 20 s it is
  // far below 1 %, after 2 s it is still well above half of the 10° start.
  EXPECT_LT(tilt_error_rad(held_still_after_a_wrong_start(settings, 20.0, truth), truth), 2e-3);
  EXPECT_GT(tilt_error_rad(held_still_after_a_wrong_start(settings, 2.0, truth), truth), 0.05);

  settings.tilt_correction_s = 0.0;  // the paper: the gyroscope alone keeps the wrong start
  EXPECT_NEAR(tilt_error_rad(held_still_after_a_wrong_start(settings, 20.0, truth), truth), 0.17,
              1e-9);
}

TEST(AttitudeTest, TiltCorrectionLeavesTheHeadingAlone) {
  AttitudeSettings settings;
  settings.tilt_correction_s = 2.0;
  const Eigen::Matrix3d truth =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).toRotationMatrix();  // rolled, heading 0
  AttitudeEstimator attitude(settings);
  attitude.initialize(Eigen::Vector3d(0, 0, 9.81));  // flat: wrong roll, right heading
  const Eigen::Vector3d accel_body = truth.transpose() * Eigen::Vector3d(0, 0, 9.81);
  for (int i = 0; i <= 3000; ++i) attitude.observe_gravity(i * 10'000'000LL, accel_body);
  EXPECT_LT(tilt_error_rad(attitude.world_from_body(), truth), 1e-3);
  EXPECT_NEAR(attitude.heading_rad(), 0.0, 1e-9);
}

TEST(AttitudeTest, AccelerationFarFromGravityDoesNotCorrectTheTilt) {
  AttitudeSettings settings;
  settings.tilt_correction_s = 2.0;
  const Eigen::Matrix3d truth = Eigen::Matrix3d::Identity();
  // 12 m/s² sustained is not gravity (tolerance 1 m/s²): the wrong start stays.
  EXPECT_NEAR(tilt_error_rad(held_still_after_a_wrong_start(settings, 20.0, truth, 12.0), truth),
              0.17, 1e-9);
}

// A phone lying flat with a gyroscope whose z bias turns the heading by bias_radps (clockwise),
// turning truly at turn_radps (clockwise) between 20 and 30 s, in a field that is (0, 20, −40) µT
// in the world; between 40 and 50 s the field is turned by disturbance_rad and scaled by
// disturbance_scale (a steel door). After `seconds`, returns the heading error, heading − true
// heading.
struct MagneticRun {
  double heading_error_rad = 0.0;
  AttitudeEstimator::State state;
};
MagneticRun run_with_field(AttitudeSettings settings, double seconds, double bias_radps,
                           double turn_radps, double disturbance_rad = 0.0,
                           double disturbance_scale = 1.0) {
  settings.initial = InitialAttitude::kIdentity;
  AttitudeEstimator attitude(settings);
  attitude.initialize(Eigen::Vector3d(0, 0, 9.81));
  const Eigen::Vector3d field_world(0.0, 20.0, -40.0);
  double true_heading_rad = 0.0;
  constexpr std::int64_t kStepNs = 10'000'000;  // gyroscope 100 Hz, magnetometer 50 Hz
  const auto end_ns = static_cast<std::int64_t>(seconds * kNsPerS);
  for (std::int64_t t = 0; t <= end_ns; t += kStepNs) {
    const double t_s = ns_to_s(t);
    const double turn = t_s >= 20.0 && t_s < 30.0 ? turn_radps : 0.0;
    // Clockwise seen from above is a negative rate about the up axis.
    attitude.update(t, Eigen::Vector3d(0, 0, -(turn + bias_radps)));
    if (t > 0) true_heading_rad += turn * ns_to_s(kStepNs);
    if (t % (2 * kStepNs) == 0) {
      const Eigen::Matrix3d true_world_from_body =
          Eigen::AngleAxisd(-true_heading_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      const bool disturbed = t_s >= 40.0 && t_s < 50.0;
      const Eigen::Vector3d field =
          disturbed
              ? Eigen::Vector3d(
                    disturbance_scale *
                    (Eigen::AngleAxisd(disturbance_rad, Eigen::Vector3d::UnitZ()) * field_world))
              : field_world;
      attitude.observe_magnetic(t, true_world_from_body.transpose() * field);
    }
  }
  return {std::remainder(attitude.heading_rad() - true_heading_rad, 2.0 * M_PI), attitude.state()};
}

TEST(AttitudeTest, MagneticHeadingIsOffUnlessAsked) {
  const MagneticRun run = run_with_field({}, 100.0, 0.01, 0.0);
  EXPECT_NEAR(run.heading_error_rad, 1.0, 1e-6);  // the bias alone: 0.01 rad/s for 100 s
  EXPECT_EQ(run.state.magnetic_corrections, 0u);
}

TEST(AttitudeTest, ACleanFieldHoldsTheHeadingAgainstAGyroscopeBias) {
  AttitudeSettings settings;
  settings.magnetic_correction_s = 10.0;
  const MagneticRun run = run_with_field(settings, 100.0, 0.01, 0.0);
  // The field is trusted after 10 s of running values, when the heading has drifted 0.1 rad;
  // from there a first-order pull against a constant drift settles at drift × τ = 0.1 rad more.
  EXPECT_NEAR(run.heading_error_rad, 0.2, 0.02);
  EXPECT_GT(run.state.magnetic_corrections, 4000u);
}

TEST(AttitudeTest, ATrueTurnIsKeptAndNotPulledBack) {
  AttitudeSettings settings;
  settings.magnetic_correction_s = 10.0;
  // 90° to the right between 20 and 30 s with the same bias: the field turns with the phone, so
  // the turn is kept and the error settles as without it (0.2 rad; 0.6 on the gyroscope alone).
  const MagneticRun run = run_with_field(settings, 60.0, 0.01, M_PI / 20.0);
  EXPECT_NEAR(run.heading_error_rad, 0.2, 0.02);
  EXPECT_GT(run.state.magnetic_corrections, 2000u);
  EXPECT_LE(run.state.magnetic_rejected, 501u);  // the first 10 s only, while the values settle
}

TEST(AttitudeTest, AFieldThatTurnsAndGrowsIsNotTrusted) {
  AttitudeSettings settings;
  settings.magnetic_correction_s = 10.0;
  // Turned by 40° and 30 % stronger for 10 s: the gyroscope alone meanwhile, so the heading goes
  // on drifting from its settled 0.2 rad by the bias (0.1 rad) instead of being pulled 40° away.
  const MagneticRun disturbed = run_with_field(settings, 50.0, 0.01, 0.0, 0.7, 1.3);
  EXPECT_NEAR(disturbed.heading_error_rad, 0.3, 0.03);
  EXPECT_GE(disturbed.state.magnetic_rejected, 499u);
  // Trusted anyway (no gate), it is pulled towards the turned field: a field turned 40°
  // anticlockwise reads as the phone having turned clockwise.
  settings.magnetic_norm_tolerance = 1.0;
  settings.magnetic_inclination_tolerance_rad = 1.0;
  EXPECT_GT(run_with_field(settings, 50.0, 0.01, 0.0, 0.7, 1.3).heading_error_rad, 0.5);
}

}  // namespace
}  // namespace pedonav::core

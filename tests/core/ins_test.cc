#include "core/ins.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

namespace pedonav::core {
namespace {

constexpr double kG = kStandardGravityMps2;
constexpr std::int64_t kStepNs = 10'000'000;  // 100 Hz

TEST(InertialNavigatorTest, StaysAtTheOriginAtRest) {
  InertialNavigator ins;
  for (int i = 0; i < 6000; ++i) ins.update(i * kStepNs, Eigen::Matrix3d::Identity(), {0, 0, kG});
  EXPECT_LT(ins.state().position_m.norm(), 1e-9);
}

TEST(InertialNavigatorTest, ConstantAccelerationFollowsTheEulerRecursion) {
  // v_n = n·a·dt, p_n = Σ v_k·dt = a·dt²·n(n+1)/2 for the paper's update order (v first, then p).
  InertialNavigator ins;
  const int n = 1000;
  for (int i = 0; i <= n; ++i) ins.update(i * kStepNs, Eigen::Matrix3d::Identity(), {0, 1.0, kG});
  const double dt = 0.01;
  EXPECT_NEAR(ins.state().velocity_mps.y(), n * dt, 1e-9);
  EXPECT_NEAR(ins.state().position_m.y(), dt * dt * n * (n + 1) / 2.0, 1e-9);
  EXPECT_NEAR(ins.state().position_m.z(), 0.0, 1e-9);
}

TEST(InertialNavigatorTest, AnUnestimatedTiltLeaksGravityQuadratically) {
  // The phone is pitched by θ but the navigator believes it is flat: g·sin θ appears as forward
  // acceleration, the error the paper's 3366 m INS result shows.
  const double pitch_rad = 0.1;
  const Eigen::Matrix3d true_world_from_body =
      Eigen::AngleAxisd(pitch_rad, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Vector3d accel_body = true_world_from_body.transpose() * Eigen::Vector3d(0, 0, kG);
  InertialNavigator ins;
  for (int i = 0; i <= 5000; ++i) ins.update(i * kStepNs, Eigen::Matrix3d::Identity(), accel_body);
  const double t = 50.0;
  EXPECT_NEAR(ins.state().position_m.y(), 0.5 * kG * std::sin(pitch_rad) * t * t, 2.0);
}

TEST(InertialNavigatorTest, SkipsGaps) {
  InertialNavigator ins;
  ins.update(0, Eigen::Matrix3d::Identity(), {0, 1.0, kG});
  ins.update(5'000'000'000LL, Eigen::Matrix3d::Identity(), {0, 1.0, kG});
  EXPECT_EQ(ins.state().velocity_mps.y(), 0.0);
  EXPECT_EQ(ins.state().gaps, 1u);
}

}  // namespace
}  // namespace pedonav::core

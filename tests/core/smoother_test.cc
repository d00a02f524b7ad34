#include "core/smoother.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/sample.h"

namespace pedonav::core {
namespace {

TEST(SmootherTest, SampleWindowIsTheMeanOfTheLastElevenSamples) {
  Smoother smoother({.window_samples = 11, .window_s = 0.0});
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> value(-5.0, 15.0);
  std::vector<Eigen::Vector3d> inputs;
  for (int i = 0; i < 200; ++i) {
    inputs.emplace_back(value(rng), value(rng), value(rng));
    const Eigen::Vector3d mean = smoother.update(i * 20'000'000LL, inputs.back());
    const int first = std::max(0, i - 10);
    Eigen::Vector3d expected = Eigen::Vector3d::Zero();
    for (int k = first; k <= i; ++k) expected += inputs[static_cast<std::size_t>(k)];
    expected /= static_cast<double>(i - first + 1);
    ASSERT_LT((mean - expected).norm(), 1e-12) << "at sample " << i;
    EXPECT_EQ(smoother.state().full, i >= 10);
  }
}

TEST(SmootherTest, TimeWindowSmoothsAlikeAtDifferentRates) {
  // A 2 Hz gait-like sine smoothed over 0.2 s: the result at a common instant must not depend on
  // whether the phone sampled at 50 Hz or 500 Hz (beyond the discretisation of the window).
  const auto signal = [](double t) { return Eigen::Vector3d(std::sin(2 * M_PI * 2 * t), 0, 9.8); };
  const auto smoothed_at_1s = [&](double rate_hz) {
    Smoother smoother({.window_samples = 0, .window_s = 0.2});
    Eigen::Vector3d mean;
    for (int i = 0; i <= static_cast<int>(rate_hz); ++i) {
      const double t = i / rate_hz;
      mean = smoother.update(static_cast<std::int64_t>(std::llround(t * kNsPerS)), signal(t));
    }
    return mean;
  };
  const Eigen::Vector3d slow = smoothed_at_1s(50.0);
  const Eigen::Vector3d fast = smoothed_at_1s(500.0);
  // Exact continuous mean of sin over (0.8, 1.0]: (cos(2π·2·0.8) − cos(2π·2·1.0)) / (2π·2·0.2).
  const double exact = (std::cos(4 * M_PI * 0.8) - std::cos(4 * M_PI * 1.0)) / (4 * M_PI * 0.2);
  EXPECT_NEAR(fast.x(), exact, 0.01);
  EXPECT_NEAR(slow.x(), exact, 0.05);
  EXPECT_NEAR(slow.z(), 9.8, 1e-12);
}

TEST(SmootherTest, TimeWindowIsFullOnceTheSamplesSpanIt) {
  Smoother smoother({.window_samples = 0, .window_s = 0.22});
  int samples_until_full = 0;
  for (int i = 0; !smoother.state().full && i < 100; ++i) {
    smoother.update(i * 20'000'000LL, Eigen::Vector3d::Ones());
    ++samples_until_full;
  }
  EXPECT_EQ(samples_until_full, 11);  // 11 samples of 20 ms span 0.22 s
  EXPECT_EQ(smoother.state().window_count, 11u);
}

TEST(SmootherTest, RunningSumDoesNotDriftOverLongRecordings) {
  Smoother smoother({.window_samples = 11, .window_s = 0.0});
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> value(-1e3, 1e3);
  for (int i = 0; i < 200'000; ++i) {
    smoother.update(i, Eigen::Vector3d(value(rng), value(rng), value(rng)));
  }
  for (int i = 0; i < 11; ++i) smoother.update(200'000 + i, Eigen::Vector3d(1.0, 2.0, 3.0));
  EXPECT_LT((smoother.state().mean - Eigen::Vector3d(1.0, 2.0, 3.0)).norm(), 1e-11);
}

TEST(SmootherTest, ResetForgetsTheWindow) {
  Smoother smoother;
  for (int i = 0; i < 20; ++i) smoother.update(i, Eigen::Vector3d::Constant(5.0));
  smoother.reset();
  EXPECT_FALSE(smoother.state().full);
  EXPECT_EQ(smoother.update(100, Eigen::Vector3d::Constant(1.0)), Eigen::Vector3d::Constant(1.0));
}

}  // namespace
// Timestamps further apart than an int64 holds (multipart_fuzz, UBSan: signed overflow in the
// span): the window is full, and nothing wraps around.
TEST(SmootherTest, TimesFurtherApartThanInt64HoldsDoNotOverflow) {
  Smoother smoother({.window_samples = 11, .window_s = 0.22});
  smoother.update(-6'130'623'600'040'000'000, Eigen::Vector3d(1.0, 0.0, 0.0));
  const Eigen::Vector3d& mean =
      smoother.update(6'130'623'600'040'000'000, Eigen::Vector3d(3.0, 0.0, 0.0));
  EXPECT_TRUE(smoother.state().full);
  EXPECT_EQ(smoother.state().window_count, 1u);  // the first sample is far outside the window
  EXPECT_EQ(mean.x(), 3.0);
  EXPECT_EQ(saturating_sub(INT64_MAX, -1), INT64_MAX);
  EXPECT_EQ(saturating_sub(INT64_MIN, 1), INT64_MIN);
  EXPECT_EQ(saturating_add(INT64_MAX, 1), INT64_MAX);
}

}  // namespace pedonav::core

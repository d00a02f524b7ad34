#pragma once

#include <Eigen/Core>
#include <optional>
#include <span>
#include <vector>

#include "core/calibration.h"
#include "core/sample.h"

namespace pedonav::core {

// Still-stretch detection: a window is still when the accelerometer's spread (standard deviation
// of each axis) stays below a bound, as it does on a table; a hand-held phone is never still.
struct StillSegmentSettings {
  double min_duration_s = 1.0;       // shorter pauses are not trusted
  double max_accel_std_mps2 = 0.05;  // per-axis standard deviation bound
};

// A still stretch of one sensor's samples and its mean value.
struct StillSegment {
  std::int64_t start_t_ns = 0;
  std::int64_t end_t_ns = 0;
  std::size_t sample_count = 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
};

// Maximal still stretches of a time-ordered accelerometer stream.
std::vector<StillSegment> find_still_segments(std::span<const Sample> accelerometer,
                                              const StillSegmentSettings& settings);

// Mean of the gyroscope samples inside [start_t_ns, end_t_ns]: its bias while at rest (the scale
// stays 1). Empty when no sample falls inside.
std::optional<Eigen::Vector3d> estimate_gyro_bias(std::span<const Sample> gyroscope,
                                                  std::int64_t start_t_ns, std::int64_t end_t_ns);

// Multi-position accelerometer calibration: finds per-axis K and b such that every still mean m_i
// satisfies |(m_i − b) ⊘ K| = g, by Gauss–Newton from the axis-aligned six-position guess.
// Needs at least six means spanning both signs of every axis; empty when they do not, or when the
// solution does not converge.
std::optional<AxisCalibration> estimate_accel_calibration(std::span<const Eigen::Vector3d> means,
                                                          double gravity_mps2);

}  // namespace pedonav::core

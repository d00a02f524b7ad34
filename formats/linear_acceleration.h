#pragma once

#include <Eigen/Core>
#include <optional>
#include <span>
#include <vector>

#include "core/sample.h"

namespace pedonav::formats {

// Linear acceleration (gravity removed: phyphox's "Acceleration (without g)", Android's
// TYPE_LINEAR_ACCELERATION, an app's "user acceleration") and the accelerometer with gravity the
// pipeline reads.

// The units a stream restored this way is reported in (formats::StreamReport::units).
inline constexpr const char* kRestoredGravityUnits =
    "m/s², linear (without g): gravity put back along the steps' bounce";

// Acceleration with gravity rebuilt from linear acceleration, so its steps can be counted:
// standard gravity is put back along the dominant axis of the step-band linear acceleration
// (above a stride's ~1 Hz swing, which the thigh or a swinging arm adds), tracked by one power
// iteration per sample on its covariance over the last few steps. That axis is the one each step's
// bounce moves the phone along, the vertical for a phone held in front, in a front pocket or a
// bag, so |a| is g plus the vertical bounce as from a real accelerometer. Its sign starts as the
// screen's up (+z) and stays continuous. The tilt it implies, and so a gyroscope's heading, is
// only a guess; the step count and step lengths are what it is for. Measured with `pedonav eval
// --linear-acceleration` (README, Input formats): a back pocket and a swinging arm, where the
// stride dominates every axis, still count half the steps.
struct GravityRestoration {
  double stride_time_constant_s = 0.15;  // low-pass removed first: ~1 Hz cut-off
  double axis_time_constant_s = 2.0;     // the covariance's memory: a few steps
};
std::vector<core::Sample> restore_gravity(std::span<const core::Sample> linear,
                                          const GravityRestoration& settings = {});

// The same, a sample at a time, for a stream that arrives in pieces (`pedonav pull`): fed the
// same samples it gives what restore_gravity gives, bit for bit.
class GravityRestorer {
 public:
  explicit GravityRestorer(const GravityRestoration& settings = {}) : settings_(settings) {}
  core::Sample restore(const core::Sample& linear);

 private:
  GravityRestoration settings_;
  Eigen::Matrix3d covariance_ = Eigen::Matrix3d::Zero();
  Eigen::Vector3d up_ = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d slow_ = Eigen::Vector3d::Zero();  // below the step band: a stride's swing
  std::optional<std::int64_t> previous_t_ns_;
};

// The other way, to measure restore_gravity on walks recorded with gravity: gravity estimated by a
// first-order low-pass per axis (time constant time_constant_s, started at the first sample) and
// subtracted, as a phone without sensor fusion would.
std::vector<core::Sample> remove_gravity(std::span<const core::Sample> with_gravity,
                                         double time_constant_s = 1.0);

}  // namespace pedonav::formats

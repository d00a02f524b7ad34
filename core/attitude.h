#pragma once

#include <Eigen/Core>

namespace pedonav::core {

enum class InitialAttitude {
  kFromGravity,  // tilt from the first full accelerometer window; heading 0 along the phone's top
  kIdentity,     // body frame = local frame: assumes the phone starts flat, as the paper's INS does
};

struct AttitudeSettings {
  InitialAttitude initial = InitialAttitude::kFromGravity;
  double max_gap_s = 0.5;  // a longer pause between gyroscope samples is not integrated
};

// Strapdown attitude from the gyroscope alone (the paper's updateAtt): the direction-cosine matrix
// world_from_body is advanced by C ← C·exp(skew(ω·dt)) and re-orthonormalised after every update.
// The local (world) frame has Z up and Y along the phone's initial forward direction (its top edge
// projected on the horizontal), X to the right; heading is clockwise from Y towards X. Tilt is set
// once from gravity and then drifts with the gyroscope bias (the paper's phone: ~0.4°/s on x and y
// before calibration); heading drifts with the z bias (~1.5° per minute after calibration).
// Heading is undefined when the phone's top points straight up or down.
class AttitudeEstimator {
 public:
  struct State {
    bool initialized = false;
    std::uint64_t updates = 0;
    std::uint64_t gaps = 0;  // gyroscope pauses longer than max_gap_s, not integrated
  };

  explicit AttitudeEstimator(const AttitudeSettings& settings = {});

  // Sets the tilt from a specific-force reading at rest (or identity, per settings).
  void initialize(const Eigen::Vector3d& accel_body_mps2);
  // Integrates the rate measured at t_ns over the interval since the previous rate.
  void update(std::int64_t t_ns, const Eigen::Vector3d& gyro_body_radps);
  void reset();

  const Eigen::Matrix3d& world_from_body() const { return world_from_body_; }
  // Heading of the phone's top edge in (−π, π].
  double heading_rad() const;
  const State& state() const { return state_; }

 private:
  AttitudeSettings settings_;
  std::int64_t max_gap_ns_ = 0;
  Eigen::Matrix3d world_from_body_ = Eigen::Matrix3d::Identity();
  std::int64_t last_t_ns_ = 0;
  bool has_last_ = false;
  State state_;
};

// Rotation whose Z axis is the measured up direction and whose Y axis is the body Y axis projected
// on the horizontal (body −Z when the top points vertically), i.e. heading 0.
Eigen::Matrix3d world_from_body_from_gravity(const Eigen::Vector3d& accel_body_mps2);

}  // namespace pedonav::core

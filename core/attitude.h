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
  // Gravity-aided tilt correction (a complementary filter, as in Mahony's): the tilt is pulled
  // towards the low-passed accelerometer's up direction with this time constant. 0 turns it off:
  // the gyroscope alone, as in the paper.
  double tilt_correction_s = 0.0;
  double gravity_filter_s = 1.0;  // time constant of the accelerometer low-pass used as gravity
  // Readings whose low-passed magnitude is further than this from g are not gravity.
  double gravity_tolerance_mps2 = 1.0;
  // Magnetometer-aided heading: the heading is pulled, with this time constant, towards where the
  // magnetic field says it has turned since the field was first seen clean. 0 turns it off (the
  // gyroscope alone). Indoors steel and wiring bend the field, so a reading counts only when its
  // norm and inclination are near their running values (time constant magnetic_reference_s).
  double magnetic_correction_s = 0.0;
  double magnetic_reference_s = 10.0;
  double magnetic_norm_tolerance = 0.05;             // fraction of the running norm
  double magnetic_inclination_tolerance_rad = 0.05;  // ~3°
};

// Strapdown attitude from the gyroscope alone (the paper's updateAtt): the direction-cosine matrix
// world_from_body is advanced by C ← C·exp(skew(ω·dt)) and re-orthonormalised after every update.
// The local (world) frame has Z up and Y along the phone's initial forward direction (its top edge
// projected on the horizontal), X to the right; heading is clockwise from Y towards X. Tilt is set
// once from gravity and then drifts with the gyroscope bias (the paper's phone: ~0.4°/s on x and y
// before calibration) unless observe_gravity() corrects it; heading drifts with the z bias (~1.5°
// per minute after calibration).
// Heading is undefined when the phone's top points straight up or down.
class AttitudeEstimator {
 public:
  struct State {
    bool initialized = false;
    std::uint64_t updates = 0;
    std::uint64_t gaps = 0;  // gyroscope pauses longer than max_gap_s, not integrated
    std::uint64_t tilt_corrections = 0;
    std::uint64_t magnetic_corrections = 0;  // readings that looked clean and corrected the heading
    // Readings not used: the first magnetic_reference_s, then those whose norm or inclination
    // were off. They still move the running values, so a change that lasts (another floor) is
    // trusted after a while; so is a disturbance that lasts as long.
    std::uint64_t magnetic_rejected = 0;
  };

  explicit AttitudeEstimator(const AttitudeSettings& settings = {});

  // Sets the tilt from a specific-force reading at rest (or identity, per settings).
  void initialize(const Eigen::Vector3d& accel_body_mps2);
  // Integrates the rate measured at t_ns over the interval since the previous rate.
  void update(std::int64_t t_ns, const Eigen::Vector3d& gyro_body_radps);
  // Low-passes a specific-force reading as gravity and corrects the tilt towards it (when
  // tilt_correction_s > 0). Heading is not observed by gravity and is left alone.
  void observe_gravity(std::int64_t t_ns, const Eigen::Vector3d& accel_body_mps2);
  // Corrects the heading towards the magnetic field's (when magnetic_correction_s > 0) with a
  // reading of the field in the body frame (any unit).
  void observe_magnetic(std::int64_t t_ns, const Eigen::Vector3d& field_body);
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
  Eigen::Vector3d gravity_body_mps2_ = Eigen::Vector3d::Zero();  // low-passed specific force
  std::int64_t last_gravity_t_ns_ = 0;
  double gravity_gain_dt_s_ = -1.0;  // the interval gravity_gain_ was computed for
  double gravity_gain_ = 0.0;
  bool has_gravity_ = false;
  // The field's running norm and inclination, and its horizontal direction when first clean.
  std::int64_t last_magnetic_t_ns_ = 0;
  double magnetic_seen_s_ = -1.0;  // < 0 before the first reading
  double field_norm_ = 0.0;
  double field_inclination_rad_ = 0.0;
  double field_reference_rad_ = 0.0;
  bool has_field_reference_ = false;
  State state_;
};

// Rotation whose Z axis is the measured up direction and whose Y axis is the body Y axis projected
// on the horizontal (body −Z when the top points vertically), i.e. heading 0.
Eigen::Matrix3d world_from_body_from_gravity(const Eigen::Vector3d& accel_body_mps2);

}  // namespace pedonav::core

#include "core/attitude.h"

#include <Eigen/Geometry>
#include <cmath>

#include "core/ins.h"
#include "core/sample.h"
#include "core/so3.h"

namespace pedonav::core {

Eigen::Matrix3d world_from_body_from_gravity(const Eigen::Vector3d& accel_body_mps2) {
  constexpr double kMinHorizontal = 1e-3;
  if (accel_body_mps2.norm() <= 0.0 || !accel_body_mps2.allFinite()) {
    return Eigen::Matrix3d::Identity();
  }
  const Eigen::Vector3d up_body = accel_body_mps2.normalized();
  Eigen::Vector3d forward_body = Eigen::Vector3d::UnitY() - up_body.y() * up_body;
  if (forward_body.norm() < kMinHorizontal) {
    forward_body = -Eigen::Vector3d::UnitZ() + up_body.z() * up_body;
  }
  forward_body.normalize();
  const Eigen::Vector3d right_body = forward_body.cross(up_body);
  Eigen::Matrix3d world_from_body;
  world_from_body.row(0) = right_body.transpose();
  world_from_body.row(1) = forward_body.transpose();
  world_from_body.row(2) = up_body.transpose();
  return world_from_body;
}

AttitudeEstimator::AttitudeEstimator(const AttitudeSettings& settings)
    : settings_(settings), max_gap_ns_(static_cast<std::int64_t>(settings.max_gap_s * kNsPerS)) {}

void AttitudeEstimator::initialize(const Eigen::Vector3d& accel_body_mps2) {
  world_from_body_ = settings_.initial == InitialAttitude::kFromGravity
                         ? world_from_body_from_gravity(accel_body_mps2)
                         : Eigen::Matrix3d::Identity();
  state_.initialized = true;
}

void AttitudeEstimator::update(std::int64_t t_ns, const Eigen::Vector3d& gyro_body_radps) {
  const std::int64_t dt_ns = t_ns - last_t_ns_;
  const bool integrate = has_last_ && state_.initialized && dt_ns <= max_gap_ns_;
  if (has_last_ && state_.initialized && dt_ns > max_gap_ns_) ++state_.gaps;
  last_t_ns_ = t_ns;
  has_last_ = true;
  if (!integrate) return;

  const double dt_s = ns_to_s(dt_ns);
  const Eigen::Matrix3d body_from_next = exp_so3(gyro_body_radps * dt_s);
  world_from_body_ = orthonormalize(world_from_body_ * body_from_next);
  ++state_.updates;
}

void AttitudeEstimator::observe_gravity(std::int64_t t_ns, const Eigen::Vector3d& accel_body_mps2) {
  if (settings_.tilt_correction_s <= 0.0 || !accel_body_mps2.allFinite()) return;
  const double dt_s = has_gravity_ ? ns_to_s(t_ns - last_gravity_t_ns_) : 0.0;
  last_gravity_t_ns_ = t_ns;
  if (!has_gravity_ || dt_s < 0.0 || dt_s > settings_.max_gap_s) {
    gravity_body_mps2_ = accel_body_mps2;  // (re)start the low-pass after a pause
    has_gravity_ = true;
    return;
  }
  // Sampling intervals repeat: the low-pass gain is recomputed only when the interval changes.
  if (dt_s != gravity_gain_dt_s_) {
    gravity_gain_dt_s_ = dt_s;
    gravity_gain_ = 1.0 - std::exp(-dt_s / settings_.gravity_filter_s);
  }
  gravity_body_mps2_ += gravity_gain_ * (accel_body_mps2 - gravity_body_mps2_);
  const double magnitude_mps2 = gravity_body_mps2_.norm();
  if (!state_.initialized ||
      std::abs(magnitude_mps2 - kStandardGravityMps2) > settings_.gravity_tolerance_mps2) {
    return;
  }
  // Rotating the body by θ moves the predicted up u towards the measured m: θ ∝ m × u.
  const Eigen::Vector3d up_predicted_body = world_from_body_.row(2).transpose();
  const Eigen::Vector3d up_measured_body = gravity_body_mps2_ / magnitude_mps2;
  const Eigen::Vector3d rotation_rad =
      up_measured_body.cross(up_predicted_body) * (dt_s / settings_.tilt_correction_s);
  world_from_body_ = orthonormalize(world_from_body_ * exp_so3(rotation_rad));
  ++state_.tilt_corrections;
}

void AttitudeEstimator::observe_magnetic(std::int64_t t_ns, const Eigen::Vector3d& field_body) {
  if (settings_.magnetic_correction_s <= 0.0 || !state_.initialized || !field_body.allFinite()) {
    return;
  }
  const Eigen::Vector3d field_world = world_from_body_ * field_body;
  const double horizontal = std::hypot(field_world.x(), field_world.y());
  const double norm = field_world.norm();
  if (horizontal <= 0.0) return;
  const double inclination_rad = std::atan2(-field_world.z(), horizontal);
  const double dt_s = magnetic_seen_s_ >= 0.0 ? ns_to_s(t_ns - last_magnetic_t_ns_) : 0.0;
  last_magnetic_t_ns_ = t_ns;
  if (magnetic_seen_s_ < 0.0 || dt_s < 0.0 || dt_s > settings_.max_gap_s) {
    // (Re)start the running values; a pause may have moved the phone anywhere.
    magnetic_seen_s_ = 0.0;
    field_norm_ = norm;
    field_inclination_rad_ = inclination_rad;
    return;
  }
  const bool clean =
      magnetic_seen_s_ >= settings_.magnetic_reference_s &&
      std::abs(norm - field_norm_) <= settings_.magnetic_norm_tolerance * field_norm_ &&
      std::abs(inclination_rad - field_inclination_rad_) <=
          settings_.magnetic_inclination_tolerance_rad;
  const double running_gain = dt_s / (settings_.magnetic_reference_s + dt_s);
  field_norm_ += running_gain * (norm - field_norm_);
  field_inclination_rad_ += running_gain * (inclination_rad - field_inclination_rad_);
  magnetic_seen_s_ += dt_s;
  if (!clean) {
    ++state_.magnetic_rejected;
    return;
  }
  // Clockwise from Y, as the heading: a heading that drifted by ε turns the field by ε too.
  const double direction_rad = std::atan2(field_world.x(), field_world.y());
  if (!has_field_reference_) {
    field_reference_rad_ = direction_rad;
    has_field_reference_ = true;
    return;
  }
  const double drift_rad = std::remainder(direction_rad - field_reference_rad_, 2.0 * M_PI);
  const double correction_rad = drift_rad * dt_s / (settings_.magnetic_correction_s + dt_s);
  // A turn about the world's up axis, counter-clockwise: it takes the heading back by the drift.
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(correction_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  world_from_body_ = orthonormalize(turn * world_from_body_);
  ++state_.magnetic_corrections;
}

void AttitudeEstimator::reset() { *this = AttitudeEstimator(settings_); }

double AttitudeEstimator::heading_rad() const {
  const Eigen::Vector3d forward_world = world_from_body_.col(1);
  return std::atan2(forward_world.x(), forward_world.y());
}

}  // namespace pedonav::core

#pragma once

#include <Eigen/Geometry>
#include <optional>

#include "core/ins.h"

namespace pedonav::formats {

// What Sensor Logger's CSV export and its HTTP push have in common: units to detect, and the
// OS's attitude to tell iOS's accelerometer signs from Android's.

// 1.0 for m/s², 9.80665 for g, from a magnitude of gravity; nullopt when it is neither.
inline std::optional<double> sensorlogger_unit_scale(double gravity_magnitude) {
  if (gravity_magnitude > 0.8 && gravity_magnitude < 1.2) return core::kStandardGravityMps2;
  if (gravity_magnitude > 7.8 && gravity_magnitude < 11.8) return 1.0;
  return std::nullopt;
}

// Up in the body frame from the OS's attitude quaternion (world_from_body, world z up).
inline Eigen::Vector3d up_in_body(double qw, double qx, double qy, double qz) {
  const Eigen::Quaterniond world_from_body(qw, qx, qy, qz);
  return world_from_body.normalized().toRotationMatrix().row(2).transpose();
}

}  // namespace pedonav::formats

#pragma once

#include <Eigen/Core>

namespace pedonav::core {

// Per-axis sensor error model of the paper: raw = K ⊙ true + b (+ noise), so
// true = (raw − b) ⊘ K. K is dimensionless, b is in the sensor's unit (m/s² or rad/s).
// Cross-axis misalignment is not modelled; a scale of zero is rejected by is_valid().
struct AxisCalibration {
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();  // K, per axis
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();   // b, per axis, sensor units
};

// Calibration of the two inertial sensors of one device.
struct Calibration {
  AxisCalibration accelerometer;  // b in m/s²
  AxisCalibration gyroscope;      // b in rad/s
};

// true = (raw − b) ⊘ K.
Eigen::Vector3d apply(const AxisCalibration& calibration, const Eigen::Vector3d& raw);

// raw = K ⊙ true + b: the inverse of apply(), used by the simulator to corrupt true signals.
Eigen::Vector3d distort(const AxisCalibration& calibration, const Eigen::Vector3d& truth);

// Every scale finite and away from zero, every bias finite.
bool is_valid(const AxisCalibration& calibration);

// The values Saleh, Aleksandrov and Muzychenko (2012) measured on their phone. The third gyroscope
// scale is lost in the paper's text; 1.0 is used.
Calibration saleh2012_calibration();

}  // namespace pedonav::core

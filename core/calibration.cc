#include "core/calibration.h"

#include <cmath>

namespace pedonav::core {

Eigen::Vector3d apply(const AxisCalibration& calibration, const Eigen::Vector3d& raw) {
  return (raw - calibration.bias).cwiseQuotient(calibration.scale);
}

Eigen::Vector3d distort(const AxisCalibration& calibration, const Eigen::Vector3d& truth) {
  return calibration.scale.cwiseProduct(truth) + calibration.bias;
}

bool is_valid(const AxisCalibration& calibration) {
  constexpr double kMinScale = 1e-3;
  return calibration.scale.allFinite() && calibration.bias.allFinite() &&
         (calibration.scale.array().abs() > kMinScale).all();
}

Calibration saleh2012_calibration() {
  Calibration calibration;
  calibration.accelerometer.scale = {0.975, 0.985, 0.9367};
  calibration.accelerometer.bias = {0.29685, -0.3553, -0.02};
  calibration.gyroscope.scale = {1.037, 0.989, 1.0};
  calibration.gyroscope.bias = {0.00636, -0.00473, -0.00051};
  return calibration;
}

}  // namespace pedonav::core

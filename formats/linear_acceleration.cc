#include "formats/linear_acceleration.h"

#include <Eigen/Core>
#include <algorithm>

#include "core/ins.h"

namespace pedonav::formats {
namespace {

constexpr double kMaxStepS = 0.1;  // a gap counts as this much time for the filters

// The weight of a new sample in a first-order filter of time constant tau_s after dt_s.
double blend(std::int64_t dt_ns, double tau_s) {
  const double dt_s = std::clamp(core::ns_to_s(dt_ns), 0.0, kMaxStepS);
  return dt_s / (tau_s + dt_s);
}

}  // namespace

std::vector<core::Sample> restore_gravity(std::span<const core::Sample> linear,
                                          const GravityRestoration& settings) {
  std::vector<core::Sample> restored;
  restored.reserve(linear.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d slow = Eigen::Vector3d::Zero();  // below the step band: a stride's swing
  for (std::size_t i = 0; i < linear.size(); ++i) {
    const core::Sample& sample = linear[i];
    const std::int64_t dt_ns = i == 0 ? 0 : sample.t_ns - linear[i - 1].t_ns;
    slow += (i == 0 ? 1.0 : blend(dt_ns, settings.stride_time_constant_s)) * (sample.value - slow);
    const Eigen::Vector3d bounce = sample.value - slow;
    const double weight = i == 0 ? 1.0 : blend(dt_ns, settings.axis_time_constant_s);
    covariance += weight * (bounce * bounce.transpose() - covariance);
    const Eigen::Vector3d next = covariance * up;
    if (next.norm() > 1e-9) up = next.normalized();  // uᵀCu ≥ 0: the sign stays
    restored.push_back(
        {sample.t_ns, sample.sensor, sample.value + core::kStandardGravityMps2 * up});
  }
  return restored;
}

std::vector<core::Sample> remove_gravity(std::span<const core::Sample> with_gravity,
                                         double time_constant_s) {
  std::vector<core::Sample> linear;
  linear.reserve(with_gravity.size());
  Eigen::Vector3d gravity = with_gravity.empty() ? Eigen::Vector3d::Zero() : with_gravity[0].value;
  for (std::size_t i = 0; i < with_gravity.size(); ++i) {
    const core::Sample& sample = with_gravity[i];
    if (i > 0) {
      gravity +=
          blend(sample.t_ns - with_gravity[i - 1].t_ns, time_constant_s) * (sample.value - gravity);
    }
    linear.push_back({sample.t_ns, sample.sensor, sample.value - gravity});
  }
  return linear;
}

}  // namespace pedonav::formats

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

core::Sample GravityRestorer::restore(const core::Sample& linear) {
  const std::int64_t dt_ns = previous_t_ns_ ? linear.t_ns - *previous_t_ns_ : 0;
  const bool first = !previous_t_ns_;
  previous_t_ns_ = linear.t_ns;
  slow_ += (first ? 1.0 : blend(dt_ns, settings_.stride_time_constant_s)) * (linear.value - slow_);
  const Eigen::Vector3d bounce = linear.value - slow_;
  const double weight = first ? 1.0 : blend(dt_ns, settings_.axis_time_constant_s);
  covariance_ += weight * (bounce * bounce.transpose() - covariance_);
  const Eigen::Vector3d next = covariance_ * up_;
  if (next.norm() > 1e-9) up_ = next.normalized();  // uᵀCu ≥ 0: the sign stays
  return {linear.t_ns, linear.sensor, linear.value + core::kStandardGravityMps2 * up_};
}

std::vector<core::Sample> restore_gravity(std::span<const core::Sample> linear,
                                          const GravityRestoration& settings) {
  GravityRestorer restorer(settings);
  std::vector<core::Sample> restored;
  restored.reserve(linear.size());
  for (const core::Sample& sample : linear) restored.push_back(restorer.restore(sample));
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

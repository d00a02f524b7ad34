#include "core/ins.h"

#include "core/sample.h"

namespace pedonav::core {

InertialNavigator::InertialNavigator(const InertialNavigatorSettings& settings)
    : settings_(settings), max_gap_ns_(static_cast<std::int64_t>(settings.max_gap_s * kNsPerS)) {}

void InertialNavigator::update(std::int64_t t_ns, const Eigen::Matrix3d& world_from_body,
                               const Eigen::Vector3d& accel_body_mps2) {
  const std::int64_t dt_ns = t_ns - last_t_ns_;
  const bool integrate = has_last_ && dt_ns <= max_gap_ns_;
  if (has_last_ && !integrate) ++state_.gaps;
  last_t_ns_ = t_ns;
  has_last_ = true;
  if (!integrate) return;

  const double dt_s = ns_to_s(dt_ns);
  const Eigen::Vector3d accel_world =
      world_from_body * accel_body_mps2 - Eigen::Vector3d(0.0, 0.0, settings_.gravity_mps2);
  state_.velocity_mps += accel_world * dt_s;
  state_.position_m += state_.velocity_mps * dt_s;
  ++state_.updates;
}

void InertialNavigator::reset() { *this = InertialNavigator(settings_); }

}  // namespace pedonav::core

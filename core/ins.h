#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace pedonav::core {

inline constexpr double kStandardGravityMps2 = 9.80665;

struct InertialNavigatorSettings {
  double gravity_mps2 = kStandardGravityMps2;
  double max_gap_s = 0.5;  // a longer pause between accelerometer samples is not integrated
};

// Pure inertial position (the paper's updatePos): a_world = C·a_body − g·Z, v += a_world·dt,
// p += v·dt, from rest at the origin. Kept to show why pedestrian navigation counts steps instead:
// a tilt error θ leaks g·sin θ into the horizontal and the position error grows with t², a
// gyroscope bias with t³ (the paper's 66 m walk ends 3366 m away).
class InertialNavigator {
 public:
  struct State {
    Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
    Eigen::Vector3d velocity_mps = Eigen::Vector3d::Zero();
    std::uint64_t updates = 0;
    std::uint64_t gaps = 0;
  };

  explicit InertialNavigator(const InertialNavigatorSettings& settings = {});

  void update(std::int64_t t_ns, const Eigen::Matrix3d& world_from_body,
              const Eigen::Vector3d& accel_body_mps2);
  void reset();
  const State& state() const { return state_; }

 private:
  InertialNavigatorSettings settings_;
  std::int64_t max_gap_ns_ = 0;
  std::int64_t last_t_ns_ = 0;
  bool has_last_ = false;
  State state_;
};

}  // namespace pedonav::core

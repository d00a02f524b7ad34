#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace pedonav::core {

// One detected step and where it took the walker, in the local frame (metres, Y = initial forward).
struct Step {
  std::int64_t t_ns = 0;
  std::uint64_t index = 0;  // 0-based order in the session
  double length_m = 0.0;
  double heading_rad = 0.0;                              // in (−π, π], clockwise from Y
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();  // after the step
};

// Heading over the steps, unwrapped so that a walk around a loop does not jump at ±π.
struct HeadingStats {
  double first_rad = 0.0;
  double last_rad = 0.0;
  double mean_rad = 0.0;
  double min_rad = 0.0;
  double max_rad = 0.0;
};

// Step-and-heading positioning (the paper's step mode): each step moves the position by its length
// along the current heading, p += d·(sin ψ, cos ψ); the path length is D = Σ d. Errors: a wrong
// step length scales D; heading drift bends the track.
class StepPositioner {
 public:
  struct State {
    Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
    double distance_m = 0.0;
    std::uint64_t steps = 0;
    HeadingStats heading;
  };

  // Advances by one step taken at t_ns and returns it.
  Step advance(std::int64_t t_ns, double heading_rad, double length_m);
  void reset() { *this = StepPositioner(); }
  const State& state() const { return state_; }

 private:
  double heading_sum_rad_ = 0.0;
  State state_;
};

}  // namespace pedonav::core

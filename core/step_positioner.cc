#include "core/step_positioner.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace pedonav::core {
namespace {

// Angle in (−π, π].
double wrap_rad(double angle_rad) {
  const double wrapped = std::remainder(angle_rad, 2.0 * std::numbers::pi);
  return wrapped <= -std::numbers::pi ? wrapped + 2.0 * std::numbers::pi : wrapped;
}

}  // namespace

Step StepPositioner::advance(std::int64_t t_ns, double heading_rad, double length_m) {
  const Eigen::Vector2d displacement_m =
      length_m * Eigen::Vector2d(std::sin(heading_rad), std::cos(heading_rad));
  const Eigen::Vector2d position_m = state_.position_m + displacement_m;
  const double unwrapped_rad =
      state_.steps == 0 ? heading_rad
                        : state_.heading.last_rad + wrap_rad(heading_rad - state_.heading.last_rad);

  const Step step{t_ns, state_.steps, length_m, heading_rad, position_m};
  HeadingStats& heading = state_.heading;
  heading.first_rad = state_.steps == 0 ? unwrapped_rad : heading.first_rad;
  heading.min_rad = state_.steps == 0 ? unwrapped_rad : std::min(heading.min_rad, unwrapped_rad);
  heading.max_rad = state_.steps == 0 ? unwrapped_rad : std::max(heading.max_rad, unwrapped_rad);
  heading.last_rad = unwrapped_rad;
  heading_sum_rad_ += unwrapped_rad;
  state_.position_m = position_m;
  state_.distance_m += length_m;
  ++state_.steps;
  heading.mean_rad = heading_sum_rad_ / static_cast<double>(state_.steps);
  return step;
}

}  // namespace pedonav::core

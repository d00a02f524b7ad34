#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "core/step_positioner.h"
#include "formats/recording.h"

namespace pedonav::eval {

// The maths of `pedonav eval`, free of I/O: summary statistics over recordings, the step track as a
// function of time, and its comparison with reference positions.

// n, median, 90th percentile and maximum of a metric over recordings. Percentiles interpolate
// linearly between order statistics (numpy's default). With n == 0 the others are 0.
struct Statistics {
  std::size_t n = 0;
  double median = 0.0;
  double p90 = 0.0;
  double max = 0.0;
};
Statistics statistics(std::vector<double> values);

// The p-th percentile (0-100) of values sorted ascending, interpolated linearly; values non-empty.
double percentile(std::span<const double> sorted, double p);

// The walker's position at t_ns on the step track (starting at the origin): each step moves the
// walker from the previous step's position to its own, linearly over the time before its detection
// (the interval since the previous step, for the first step the interval to the second, at most
// kMaxStepDurationS), so a stop holds the position.
inline constexpr double kMaxStepDurationS = 1.0;
Eigen::Vector2d position_at(const std::vector<core::Step>& steps, std::int64_t t_ns);

// A rigid planar transform (rotation, then translation) from the track's frame to the reference
// frame: reference = rotation · track + translation.
struct Alignment {
  Eigen::Matrix2d rotation = Eigen::Matrix2d::Identity();
  Eigen::Vector2d translation = Eigen::Vector2d::Zero();
  std::size_t heading_segment = 0;  // k: the direction from reference point 0 to k was used
  Eigen::Vector2d apply(const Eigen::Vector2d& track_m) const {
    return rotation * track_m + translation;
  }
};

// Puts the track's position at the first reference time on the first reference point and turns
// the track's displacement over the first reference segment onto that segment (the initial
// heading). track_m[i] is the track's position at reference point i's time. A segment shorter than
// min_segment_m, on the track or in the reference, cannot give a direction: then the displacement
// from point 0 to the first point k far enough on both is used. nullopt when there is none.
std::optional<Alignment> align_start(const std::vector<Eigen::Vector2d>& track_m,
                                     const std::vector<Eigen::Vector2d>& reference_m,
                                     double min_segment_m = 1.0);

// The error at each reference point after align_start: |aligned track position − reference|.
struct ReferenceErrors {
  std::vector<double> errors_m;  // one per reference point; the first is 0 by construction
  double mean_m = 0.0;           // over the points after the first
  double max_m = 0.0;
  std::size_t heading_segment = 0;  // as in Alignment
};
std::optional<ReferenceErrors> reference_errors(
    const std::vector<core::Step>& steps, const std::vector<formats::ReferencePosition>& reference);

// Length of the polyline through the reference positions, in metres.
double path_length_m(const std::vector<formats::ReferencePosition>& reference);

}  // namespace pedonav::eval

#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "core/fix_filter.h"
#include "core/step_positioner.h"

namespace pedonav::core {

// What the fixes tell about a walk: the causal and the smoothed track (one point per step plus the
// start), what became of each fix, and the step-length scale and heading bias at the end.
struct TrackEstimate {
  std::vector<EstimatedPoint> filtered;    // FixFilter::served(): what a live map showed
  std::vector<EstimatedPoint> smoothed;    // every fix, also the later ones
  std::vector<FixOutcome> filtered_fixes;  // in the order of the input
  std::vector<FixOutcome> smoothed_fixes;  // used: in the smoothed track
  bool calibrated = false;                 // two fixes agreed: the four below are estimates
  double step_scale = 1.0;                 // true step length / dead reckoning's
  double step_scale_sigma = 0.0;
  double heading_bias_rad = 0.0;  // fixes' frame heading − dead reckoning's, in (−π, π]
  double heading_bias_sigma_rad = 0.0;
};

// The fixes filter (FixFilter) forward over the steps, then a Rauch–Tung–Striebel smoother back:
// the textbook fixed-interval answer for a linearised Gauss–Markov model, exact for the
// random-walk bias and scale, and O(steps) in all. A fix the filter's gate refused is tested again
// against the smoothed track; those that pass are used by a second forward and backward pass (the
// filtered track stays the first pass's: it is causal). When no two fixes agreed with the steps
// well enough to start the filter, the second pass takes them all as they are. Before the first two
// fixes the smoothed track runs the steps back from there. Without two usable fixes both tracks are
// the dead reckoning exactly, unplaced. Fixes may come in any order; the same input gives the same
// output.
TrackEstimate estimate_track(std::span<const Step> steps, std::span<const Fix> fixes,
                             const FixFilterSettings& settings = {});

// The walker's position at t_ns on an estimated track: linear over each step's duration (the time
// since the previous step, at most 1 s), held before the first and after the last point. nullopt
// when the step around t_ns is not placed at both ends.
std::optional<Eigen::Vector2d> position_at(const std::vector<EstimatedPoint>& track,
                                           std::int64_t t_ns);

}  // namespace pedonav::core

#include "eval/evaluation.h"

#include <algorithm>
#include <cmath>
#include <iterator>

namespace pedonav::eval {

double percentile(std::span<const double> sorted, double p) {
  const double rank = p / 100.0 * static_cast<double>(sorted.size() - 1);
  const auto below = static_cast<std::size_t>(std::floor(rank));
  const std::size_t above = std::min(below + 1, sorted.size() - 1);
  const double fraction = rank - static_cast<double>(below);
  return sorted[below] + fraction * (sorted[above] - sorted[below]);
}

Statistics statistics(std::vector<double> values) {
  Statistics stats;
  stats.n = values.size();
  if (values.empty()) return stats;
  std::sort(values.begin(), values.end());
  stats.median = percentile(values, 50.0);
  stats.p90 = percentile(values, 90.0);
  stats.max = values.back();
  return stats;
}

Eigen::Vector2d position_at(const std::vector<core::Step>& steps, std::int64_t t_ns) {
  const auto after =
      std::upper_bound(steps.begin(), steps.end(), t_ns,
                       [](std::int64_t t, const core::Step& step) { return t < step.t_ns; });
  if (steps.empty()) return Eigen::Vector2d::Zero();
  if (after == steps.end()) return steps.back().position_m;
  const Eigen::Vector2d from =
      after == steps.begin() ? Eigen::Vector2d::Zero() : std::prev(after)->position_m;
  const auto max_duration_ns = static_cast<std::int64_t>(kMaxStepDurationS * core::kNsPerS);
  // The first step takes as long as the interval to the second (no previous step to go by).
  const std::int64_t interval_ns = after != steps.begin() ? after->t_ns - std::prev(after)->t_ns
                                   : steps.size() > 1     ? steps[1].t_ns - steps[0].t_ns
                                                          : max_duration_ns;
  const std::int64_t duration_ns = std::min(max_duration_ns, interval_ns);
  const std::int64_t remaining_ns = after->t_ns - t_ns;
  if (remaining_ns >= duration_ns) return from;
  const double fraction =
      1.0 - static_cast<double>(remaining_ns) / static_cast<double>(duration_ns);
  return from + fraction * (after->position_m - from);
}

std::optional<Alignment> align_start(const std::vector<Eigen::Vector2d>& track_m,
                                     const std::vector<Eigen::Vector2d>& reference_m,
                                     double min_segment_m) {
  const std::size_t count = std::min(track_m.size(), reference_m.size());
  for (std::size_t k = 1; k < count; ++k) {
    const Eigen::Vector2d track_segment = track_m[k] - track_m[0];
    const Eigen::Vector2d reference_segment = reference_m[k] - reference_m[0];
    if (track_segment.norm() < min_segment_m || reference_segment.norm() < min_segment_m) {
      continue;
    }
    const double angle_rad = std::atan2(reference_segment.y(), reference_segment.x()) -
                             std::atan2(track_segment.y(), track_segment.x());
    Alignment alignment;
    alignment.rotation << std::cos(angle_rad), -std::sin(angle_rad), std::sin(angle_rad),
        std::cos(angle_rad);
    alignment.translation = reference_m[0] - alignment.rotation * track_m[0];
    alignment.heading_segment = k;
    return alignment;
  }
  return std::nullopt;
}

std::optional<ReferenceErrors> reference_errors(
    const std::vector<core::Step>& steps,
    const std::vector<formats::ReferencePosition>& reference) {
  std::vector<Eigen::Vector2d> track_m;
  std::vector<Eigen::Vector2d> reference_m;
  for (const formats::ReferencePosition& point : reference) {
    track_m.push_back(position_at(steps, point.t_ns));
    reference_m.push_back(point.position_m);
  }
  const std::optional<Alignment> alignment = align_start(track_m, reference_m);
  if (!alignment) return std::nullopt;
  ReferenceErrors errors;
  errors.heading_segment = alignment->heading_segment;
  for (std::size_t i = 0; i < track_m.size(); ++i) {
    const double error_m = (alignment->apply(track_m[i]) - reference_m[i]).norm();
    errors.errors_m.push_back(error_m);
    errors.max_m = std::max(errors.max_m, error_m);
    if (i > 0) errors.mean_m += error_m / static_cast<double>(track_m.size() - 1);
  }
  return errors;
}

double path_length_m(const std::vector<formats::ReferencePosition>& reference) {
  double length_m = 0.0;
  for (std::size_t i = 1; i < reference.size(); ++i) {
    length_m += (reference[i].position_m - reference[i - 1].position_m).norm();
  }
  return length_m;
}

}  // namespace pedonav::eval

#include "core/fix_estimator.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>

namespace pedonav::core {
namespace {

constexpr int kBias = 2;
constexpr int kLogScale = 3;
constexpr std::int64_t kMaxStepDurationNs = 1'000'000'000;

struct State {
  Eigen::Vector4d x = Eigen::Vector4d::Zero();
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Zero();
  bool valid = false;
};

struct Pass {
  std::vector<EstimatedPoint> served;
  std::vector<FixOutcome> outcomes;  // in the input's order
  std::vector<State> smoothed;       // per record
};

// The order in which the filter sees the fixes: by time, ties in input order.
std::vector<std::size_t> time_order(std::span<const Fix> fixes) {
  std::vector<std::size_t> order(fixes.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&fixes](std::size_t a, std::size_t b) {
    return fixes[a].t_ns < fixes[b].t_ns;
  });
  return order;
}

// Rauch–Tung–Striebel back from the last record; before the first estimated record, the steps
// run backwards from it with the process noise added.
std::vector<State> smooth(const std::vector<FilterRecord>& records,
                          const FixFilterSettings& settings) {
  std::vector<State> out(records.size());
  const auto first =
      std::find_if(records.begin(), records.end(), [](const FilterRecord& r) { return r.valid; });
  if (first == records.end()) return out;
  const auto j0 = static_cast<std::size_t>(first - records.begin());
  const std::size_t last = records.size() - 1;
  out[last] = {records[last].filtered, records[last].filtered_covariance, true};
  for (std::size_t j = last; j-- > j0;) {
    const FilterRecord& here = records[j];
    const FilterRecord& next = records[j + 1];
    const Eigen::Matrix4d gain = next.predicted_covariance.ldlt()
                                     .solve(next.transition * here.filtered_covariance)
                                     .transpose();
    out[j].x = here.filtered + gain * (out[j + 1].x - next.predicted);
    out[j].covariance =
        here.filtered_covariance +
        gain * (out[j + 1].covariance - next.predicted_covariance) * gain.transpose();
    out[j].valid = true;
  }
  for (std::size_t j = j0; j-- > 0;) {
    const FilterRecord& next = records[j + 1];
    const Eigen::Vector4d& x = out[j + 1].x;
    const double psi = next.heading_rad + x(kBias);
    const double length_m = std::exp(x(kLogScale)) * next.length_m;
    const Eigen::Vector2d step_m = length_m * Eigen::Vector2d(std::sin(psi), std::cos(psi));
    Eigen::Matrix4d back = Eigen::Matrix4d::Identity();
    back.block<2, 1>(0, kBias) = -length_m * Eigen::Vector2d(std::cos(psi), -std::sin(psi));
    back.block<2, 1>(0, kLogScale) = -step_m;
    const double sigma_m = settings.position_noise_per_step_m_per_m * next.length_m;
    out[j].x = x;
    out[j].x.head<2>() -= step_m;
    out[j].covariance = back * out[j + 1].covariance * back.transpose();
    out[j].covariance(0, 0) += sigma_m * sigma_m;
    out[j].covariance(1, 1) += sigma_m * sigma_m;
    out[j].valid = true;
  }
  return out;
}

Pass run(std::span<const Step> steps, std::span<const Fix> fixes,
         const std::vector<std::size_t>& order, const std::vector<bool>& forced,
         const FixFilterSettings& settings) {
  FixFilter filter(settings);
  std::size_t next = 0;
  for (const Step& step : steps) {
    for (; next < order.size() && fixes[order[next]].t_ns <= step.t_ns; ++next) {
      filter.add_fix(fixes[order[next]], forced[order[next]]);
    }
    filter.add_step(step);
  }
  for (; next < order.size(); ++next) filter.add_fix(fixes[order[next]], forced[order[next]]);
  filter.finish();
  Pass pass;
  pass.served = filter.served();
  pass.outcomes.resize(fixes.size());
  for (std::size_t k = 0; k < order.size(); ++k) pass.outcomes[order[k]] = filter.outcomes()[k];
  pass.smoothed = smooth(filter.records(), settings);
  return pass;
}

double wrap_rad(double angle_rad) {
  const double wrapped = std::remainder(angle_rad, 2.0 * std::numbers::pi);
  return wrapped <= -std::numbers::pi ? wrapped + 2.0 * std::numbers::pi : wrapped;
}

}  // namespace

TrackEstimate estimate_track(std::span<const Step> steps, std::span<const Fix> fixes,
                             const FixFilterSettings& settings) {
  TrackEstimate estimate;
  const std::vector<std::size_t> order = time_order(fixes);
  std::vector<bool> forced(fixes.size(), false);
  const Pass first = run(steps, fixes, order, forced, settings);
  estimate.filtered = first.served;
  estimate.filtered_fixes = first.outcomes;
  if (steps.empty()) {
    estimate.smoothed = first.served;
    estimate.smoothed_fixes = first.outcomes;
    return estimate;
  }
  // A refused fix that agrees with the smoothed track is used by a second pass; when no two fixes
  // agreed with the steps to start the filter, nothing contradicts any of them: all are used.
  const bool started = std::any_of(first.smoothed.begin(), first.smoothed.end(),
                                   [](const State& state) { return state.valid; });
  if (!started && fixes.size() >= 2) std::fill(forced.begin(), forced.end(), true);
  bool retried = !started && fixes.size() >= 2;
  for (std::size_t i = 0; i < fixes.size(); ++i) {
    const FixOutcome& outcome = first.outcomes[i];
    const State& state = first.smoothed[outcome.record];
    if (outcome.used || !state.valid) continue;
    FilterRecord record;
    record.length_m = outcome.record > 0 ? steps[outcome.record - 1].length_m : 0.0;
    record.heading_rad = outcome.record > 0 ? steps[outcome.record - 1].heading_rad : 0.0;
    const FixInnovation test = fix_innovation(fixes[i], record, outcome.record == 0,
                                              outcome.step_fraction, state.x, state.covariance);
    if (test.chi2 <= settings.gate_chi2) forced[i] = retried = true;
  }
  const Pass second = retried ? run(steps, fixes, order, forced, settings) : first;
  estimate.smoothed_fixes = second.outcomes;
  estimate.smoothed.resize(second.smoothed.size());
  for (std::size_t j = 0; j < second.smoothed.size(); ++j) {
    const State& state = second.smoothed[j];
    EstimatedPoint& point = estimate.smoothed[j];
    point = second.served[j];  // time, and the dead reckoning when not placed
    point.placed = state.valid;
    if (!state.valid) continue;
    point.position_m = state.x.head<2>();
    point.covariance_m2 = state.covariance.topLeftCorner<2, 2>();
  }
  const State& end = second.smoothed.back();
  if (end.valid) {
    estimate.calibrated = true;
    estimate.step_scale = std::exp(end.x(kLogScale));
    estimate.step_scale_sigma =
        estimate.step_scale * std::sqrt(end.covariance(kLogScale, kLogScale));
    estimate.heading_bias_rad = wrap_rad(end.x(kBias));
    estimate.heading_bias_sigma_rad = std::sqrt(end.covariance(kBias, kBias));
  }
  return estimate;
}

std::optional<Eigen::Vector2d> position_at(const std::vector<EstimatedPoint>& track,
                                           std::int64_t t_ns) {
  if (track.empty()) return std::nullopt;
  const auto after =
      std::upper_bound(track.begin(), track.end(), t_ns,
                       [](std::int64_t t, const EstimatedPoint& point) { return t < point.t_ns; });
  if (after == track.begin()) {
    return track.front().placed ? std::optional(track.front().position_m) : std::nullopt;
  }
  const EstimatedPoint& from = *std::prev(after);
  if (after == track.end() || !from.placed) {
    return from.placed ? std::optional(from.position_m) : std::nullopt;
  }
  if (!after->placed) return std::nullopt;
  const std::int64_t duration_ns = std::min(kMaxStepDurationNs, after->t_ns - from.t_ns);
  const std::int64_t remaining_ns = after->t_ns - t_ns;
  if (remaining_ns >= duration_ns) return from.position_m;
  const double fraction =
      1.0 - static_cast<double>(remaining_ns) / static_cast<double>(duration_ns);
  return Eigen::Vector2d(from.position_m + fraction * (after->position_m - from.position_m));
}

}  // namespace pedonav::core

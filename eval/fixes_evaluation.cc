#include "eval/fixes_evaluation.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <optional>

namespace pedonav::eval {
namespace {

using nlohmann::json;

// Linear in time between the given fixes around t_ns, held before the first and after the last.
Eigen::Vector2d interpolate(const std::vector<std::int64_t>& times_ns,
                            const std::vector<Eigen::Vector2d>& values, std::int64_t t_ns) {
  const auto after = std::upper_bound(times_ns.begin(), times_ns.end(), t_ns);
  if (after == times_ns.begin()) return values.front();
  if (after == times_ns.end()) return values.back();
  const auto k = static_cast<std::size_t>(after - times_ns.begin());
  const double fraction = static_cast<double>(t_ns - times_ns[k - 1]) /
                          static_cast<double>(times_ns[k] - times_ns[k - 1]);
  return values[k - 1] + fraction * (values[k] - values[k - 1]);
}

// The rubber band: one similarity from the steps' frame onto the fixes, then each fix's residual
// spread linearly in time to the next. nullopt with fewer than two fixes or steps that do not move.
struct RubberBand {
  Eigen::Matrix3d fixes_from_steps;
  std::vector<Eigen::Vector2d> residuals_m;
};
std::optional<RubberBand> fit_rubber_band(const std::vector<Eigen::Vector2d>& steps_m,
                                          const std::vector<Eigen::Vector2d>& fixes_m) {
  const auto count = static_cast<Eigen::Index>(steps_m.size());
  if (count < 2) return std::nullopt;
  // Dynamic rows: GCC 12 warns falsely (-Wstringop-overread) inside umeyama on Matrix2Xd.
  Eigen::MatrixXd source(2, count);
  Eigen::MatrixXd target(2, count);
  for (Eigen::Index i = 0; i < count; ++i) {
    source.col(i) = steps_m[static_cast<std::size_t>(i)];
    target.col(i) = fixes_m[static_cast<std::size_t>(i)];
  }
  const Eigen::VectorXd mean = source.rowwise().mean();
  if ((source.colwise() - mean).norm() < 1e-6) return std::nullopt;
  RubberBand band;
  band.fixes_from_steps = Eigen::umeyama(source, target, true).topLeftCorner<3, 3>();
  for (Eigen::Index i = 0; i < count; ++i) {
    const Eigen::Vector2d fitted =
        (band.fixes_from_steps * steps_m[static_cast<std::size_t>(i)].homogeneous()).hnormalized();
    band.residuals_m.push_back(fixes_m[static_cast<std::size_t>(i)] - fitted);
  }
  return band;
}

}  // namespace

FixesResult evaluate_fixes(const std::vector<core::Step>& steps,
                           const std::vector<formats::ReferencePosition>& reference,
                           const FixProtocol& protocol, const std::string& recording_id,
                           const core::FixFilterSettings& settings) {
  FixesResult result;
  const std::vector<bool> given = given_fixes(protocol, reference.size());
  const std::vector<core::Fix> fixes = make_fixes(protocol, reference, given, recording_id);
  result.given = fixes.size();
  result.estimate = core::estimate_track(steps, fixes, settings);
  for (std::size_t i = 0; i < fixes.size(); ++i) {
    const core::FixOutcome& smoothed = result.estimate.smoothed_fixes[i];
    const core::FixOutcome& filtered = result.estimate.filtered_fixes[i];
    if (smoothed.used) ++result.used;
    if (smoothed.tested && !smoothed.used) ++result.rejected;
    if (filtered.tested && !filtered.used) ++result.rejected_filtered;
  }

  std::vector<std::int64_t> fix_times_ns;
  std::vector<Eigen::Vector2d> fix_positions_m;
  std::vector<Eigen::Vector2d> steps_at_fixes_m;
  for (const core::Fix& fix : fixes) {
    fix_times_ns.push_back(fix.t_ns);
    fix_positions_m.push_back(fix.position_m);
    steps_at_fixes_m.push_back(position_at(steps, fix.t_ns));
  }
  if (fixes.empty()) return result;

  // Dead reckoning turned onto the first leg of the fixes, or of the reference with one fix.
  std::vector<Eigen::Vector2d> align_steps_m = steps_at_fixes_m;
  std::vector<Eigen::Vector2d> align_onto_m = fix_positions_m;
  if (fixes.size() < 2) {
    align_steps_m.clear();
    align_onto_m.clear();
    for (const formats::ReferencePosition& point : reference) {
      align_steps_m.push_back(position_at(steps, point.t_ns));
      align_onto_m.push_back(point.position_m);
    }
    align_onto_m.front() = fixes.front().position_m;
  }
  const std::optional<Alignment> alignment = align_start(align_steps_m, align_onto_m);
  const std::optional<RubberBand> band = fit_rubber_band(steps_at_fixes_m, fix_positions_m);

  for (std::size_t i = 0; i < reference.size(); ++i) {
    if (given[i]) continue;
    ++result.held_out;
    const std::int64_t t_ns = reference[i].t_ns;
    const Eigen::Vector2d& truth_m = reference[i].position_m;
    const auto error_m = [&truth_m](const Eigen::Vector2d& estimate_m) {
      return (estimate_m - truth_m).norm();
    };
    if (const auto smoothed = core::position_at(result.estimate.smoothed, t_ns)) {
      result.smoothed_m.push_back(error_m(*smoothed));
    }
    if (const auto filtered = core::position_at(result.estimate.filtered, t_ns)) {
      result.filtered_m.push_back(error_m(*filtered));
    } else {
      ++result.unplaced_filtered;
    }
    result.interpolation_m.push_back(error_m(interpolate(fix_times_ns, fix_positions_m, t_ns)));
    const Eigen::Vector2d steps_m = position_at(steps, t_ns);
    if (alignment) result.dead_reckoning_m.push_back(error_m(alignment->apply(steps_m)));
    if (band) {
      const Eigen::Vector2d fitted = (band->fixes_from_steps * steps_m.homogeneous()).hnormalized();
      result.rubber_band_m.push_back(
          error_m(fitted + interpolate(fix_times_ns, band->residuals_m, t_ns)));
    }
  }
  result.estimate.filtered.clear();
  result.estimate.smoothed.clear();
  return result;
}

FixesSummary summarize_fixes(const std::vector<const FixesResult*>& results) {
  FixesSummary summary;
  std::vector<double> smoothed, filtered, interpolation, dead_reckoning, rubber_band;
  const auto append = [](std::vector<double>& to, const std::vector<double>& from) {
    to.insert(to.end(), from.begin(), from.end());
  };
  for (const FixesResult* result : results) {
    ++summary.recordings;
    append(smoothed, result->smoothed_m);
    append(filtered, result->filtered_m);
    append(interpolation, result->interpolation_m);
    append(dead_reckoning, result->dead_reckoning_m);
    append(rubber_band, result->rubber_band_m);
    summary.unplaced_filtered += result->unplaced_filtered;
    summary.given += result->given;
    summary.used += result->used;
    summary.rejected += result->rejected;
  }
  summary.smoothed = statistics(std::move(smoothed));
  summary.filtered = statistics(std::move(filtered));
  summary.interpolation = statistics(std::move(interpolation));
  summary.dead_reckoning = statistics(std::move(dead_reckoning));
  summary.rubber_band = statistics(std::move(rubber_band));
  return summary;
}

namespace {

json statistics_json(const Statistics& stats) {
  if (stats.n == 0) return {{"n", 0}, {"median", nullptr}, {"p90", nullptr}, {"max", nullptr}};
  return {{"n", stats.n}, {"median", stats.median}, {"p90", stats.p90}, {"max", stats.max}};
}

}  // namespace

void add_fixes_summary(const FixesSummary& summary, json& out) {
  out["held_out_error_m"] = statistics_json(summary.smoothed);
  out["held_out_error_m_filtered"] = statistics_json(summary.filtered);
  out["held_out_unplaced_filtered"] = summary.unplaced_filtered;
  out["baselines"] = {
      {"interpolation", {{"held_out_error_m", statistics_json(summary.interpolation)}}},
      {"dead_reckoning", {{"held_out_error_m", statistics_json(summary.dead_reckoning)}}},
      {"rubber_band", {{"held_out_error_m", statistics_json(summary.rubber_band)}}}};
  out["fixes"] = {{"recordings", summary.recordings},
                  {"given", summary.given},
                  {"used", summary.used},
                  {"rejected", summary.rejected}};
}

json fixes_result_json(const FixesResult& result) {
  const core::TrackEstimate& estimate = result.estimate;
  json out = {{"given", result.given},
              {"held_out", result.held_out},
              {"used", result.used},
              {"rejected", result.rejected},
              {"rejected_filtered", result.rejected_filtered},
              {"unplaced_filtered", result.unplaced_filtered},
              {"held_out_errors_m", result.smoothed_m},
              {"held_out_errors_m_filtered", result.filtered_m},
              {"baselines",
               {{"interpolation", result.interpolation_m},
                {"dead_reckoning", result.dead_reckoning_m},
                {"rubber_band", result.rubber_band_m}}}};
  out["calibrated"] = estimate.calibrated;
  if (estimate.calibrated) {
    out["step_scale"] = estimate.step_scale;
    out["step_scale_sigma"] = estimate.step_scale_sigma;
    out["heading_bias_rad"] = estimate.heading_bias_rad;
    out["heading_bias_sigma_rad"] = estimate.heading_bias_sigma_rad;
  }
  json innovations = json::array();
  for (const core::FixOutcome& outcome : estimate.smoothed_fixes) {
    innovations.push_back({{"used", outcome.used},
                           {"tested", outcome.tested},
                           {"innovation_m", {outcome.innovation_m.x(), outcome.innovation_m.y()}},
                           {"chi2", outcome.chi2}});
  }
  out["fixes"] = innovations;
  return out;
}

}  // namespace pedonav::eval

#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/fix_estimator.h"
#include "core/step_positioner.h"
#include "eval/evaluation.h"
#include "eval/fixes_protocol.h"
#include "formats/recording.h"

namespace pedonav::eval {

// One recording under a fixes protocol: the held-out reference positions' errors, in metres, for
// the estimator's two tracks and three baselines on the same points:
// - interpolation: linear in time between the neighbouring given fixes (held outside them);
// - dead_reckoning: the steps placed at the first given fix and turned onto the first leg of the
//   given fixes (align_start), or with one fix onto the reference's first leg;
// - rubber_band: the steps fitted to all given fixes by one similarity (Umeyama), each fix's
//   residual spread linearly in time to the next (needs two fixes).
struct FixesResult {
  std::size_t given = 0;
  std::size_t held_out = 0;
  std::vector<double> smoothed_m;
  std::vector<double> filtered_m;  // the held-out points the causal track had placed
  std::size_t unplaced_filtered = 0;
  std::vector<double> interpolation_m;
  std::vector<double> dead_reckoning_m;
  std::vector<double> rubber_band_m;
  std::size_t used = 0;      // fixes in the smoothed track
  std::size_t rejected = 0;  // tested against it and refused
  std::size_t rejected_filtered = 0;
  core::TrackEstimate estimate;  // tracks cleared: only the calibration and the fixes' outcomes
};

FixesResult evaluate_fixes(const std::vector<core::Step>& steps,
                           const std::vector<formats::ReferencePosition>& reference,
                           const FixProtocol& protocol, const std::string& recording_id,
                           const core::FixFilterSettings& settings);

// Every held-out point of a group of recordings pooled.
struct FixesSummary {
  std::size_t recordings = 0;
  std::size_t given = 0;
  Statistics smoothed;
  Statistics filtered;
  std::size_t unplaced_filtered = 0;
  Statistics interpolation;
  Statistics dead_reckoning;
  Statistics rubber_band;
  std::size_t used = 0;
  std::size_t rejected = 0;
};
FixesSummary summarize_fixes(const std::vector<const FixesResult*>& results);

// Adds held_out_error_m, held_out_error_m_filtered, held_out_unplaced_filtered, baselines and
// fixes {recordings, used, rejected} to a summary object.
void add_fixes_summary(const FixesSummary& summary, nlohmann::json& out);
nlohmann::json fixes_result_json(const FixesResult& result);

}  // namespace pedonav::eval

#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "eval/eval_report.h"
#include "eval/fixes_evaluation.h"

// The fixes gate: a run of `pedonav eval --fixes P` against the figures recorded for protocol P
// in docs/fixes_baseline.json.
namespace pedonav::eval {

// How much one recording's mean held-out error (smoothed) may grow before the gate fails. The
// estimator is deterministic: an unchanged build reproduces every figure exactly.
inline constexpr double kRecordingToleranceM = 0.1;

// {held_out_error_m, held_out_error_m_filtered, held_out_unplaced_filtered, rubber_band (its
// held_out_error_m, for the reader), per_recording: {id: mean smoothed held-out error}}.
nlohmann::json fixes_baseline_entry(const FixesSummary& summary,
                                    const std::vector<RecordingResult>& results);

// What got worse against `recorded` (as fixes_baseline_entry wrote it), one line each: a median
// or p90 of either track beyond 0.005 m, fewer held-out points, more unplaced ones, a recording
// missing or its mean error grown by more than kRecordingToleranceM. Throws std::invalid_argument
// naming the field when `recorded` lacks one or holds the wrong type.
std::vector<std::string> fixes_regressions(const FixesSummary& summary,
                                           const std::vector<RecordingResult>& results,
                                           const nlohmann::json& recorded);

}  // namespace pedonav::eval

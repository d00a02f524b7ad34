#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "eval/eval_report.h"

// The accuracy gate: a run of `pedonav eval` against the figures recorded for it in
// docs/accuracy_baseline.json (written by scripts/accuracy-report.sh).
namespace pedonav::eval {

// How many percentage points one recording's absolute error may grow before the gate fails. The
// pipeline is deterministic, so an unchanged build reproduces every figure exactly; a change that
// makes one recording worse by more than this fails even when the medians hide it.
inline constexpr double kRecordingTolerancePct = 1.0;

// One run's entry: its summary (n, median, p90 and max per metric, recordings, failed) and
// "per_recording": {id: {"steps", "distance", "reference"}}, each recording's absolute errors in %
// (a metric its truth does not give is absent; a failed recording is {"failed": true}).
nlohmann::json baseline_entry(const EvalSummary& summary,
                              const std::vector<RecordingResult>& results);

// What got worse against `recorded` (an entry as baseline_entry writes it), one line each: a
// summary median, p90 or max beyond the report's rounding, a metric measured on fewer recordings,
// more recordings failed, a recorded recording missing or failing, or a recording's error grown by
// more than kRecordingTolerancePct. Empty when nothing did. Throws std::invalid_argument naming
// the field when `recorded` lacks one or holds the wrong type.
std::vector<std::string> regressions(const EvalSummary& summary,
                                     const std::vector<RecordingResult>& results,
                                     const nlohmann::json& recorded);

}  // namespace pedonav::eval

#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/pipeline.h"
#include "eval/evaluation.h"
#include "eval/fixes_evaluation.h"
#include "eval/fixes_protocol.h"
#include "eval/manifest.h"
#include "formats/recording.h"

namespace pedonav::eval {

// One recording of `pedonav eval`: imported, run through the pipeline, compared with its truth.
// Steps and distance count the steps inside the span evaluated: the truth's walk_start_s to
// walk_end_s when given (ipin: the walk lies between the first and last landmark), else the first
// to the last reference position, else the whole recording. The pipeline still sees every sample,
// so its rest detection and calibration can use what comes before the walk.
struct RecordingResult {
  std::string id;
  std::string set;
  std::string placement;
  std::string format;
  std::optional<std::string> error;  // set when the import failed; nothing else is then valid
  formats::ImportReport import;
  std::vector<std::string> notes;
  std::string span_basis;     // which of the three spans above was used
  double span_start_s = 0.0;  // from the recording's first sample
  double span_end_s = 0.0;
  std::uint64_t steps = 0;        // inside the span
  std::uint64_t steps_total = 0;  // over the whole recording
  double distance_m = 0.0;        // inside the span
  bool heading_available = false;
  Truth truth;
  std::optional<double> steps_error_pct;     // (steps − truth) / truth · 100
  std::optional<double> distance_error_pct;  // (distance − truth) / truth · 100
  std::optional<ReferenceErrors> reference;
  double reference_distance_m = 0.0;  // distance walked: the truth's, else the reference path
  std::optional<double> reference_error_pct_of_distance;  // mean error / distance walked · 100
  std::optional<FixesResult> fixes;  // under a fixes protocol, with two reference positions or more
};

// Scoring under `pedonav eval --fixes`.
struct FixesRun {
  FixProtocol protocol;
  core::FixFilterSettings settings;
};

RecordingResult evaluate_recording(const ManifestRecording& recording,
                                   const core::PipelineSettings& settings,
                                   const FixesRun* fixes = nullptr);
// The same on a recording already imported (the cross-validation runs each one many times).
RecordingResult evaluate_imported(const ManifestRecording& recording,
                                  const formats::Recording& imported,
                                  const core::PipelineSettings& settings,
                                  const FixesRun* fixes = nullptr);

// Summary over a group of results (failed ones are counted, not measured); absolute errors.
struct EvalSummary {
  std::size_t recordings = 0;
  std::size_t failed = 0;
  Statistics steps_abs_error_pct;
  Statistics distance_abs_error_pct;
  Statistics reference_error_pct_of_distance;
};
EvalSummary summarize(const std::vector<const RecordingResult*>& results);
// {recordings, failed, and {n, median, p90, max} per metric (null when n is 0)}.
nlohmann::json summary_to_json(const EvalSummary& summary);

// The fixes results of a group (those recordings that have them).
std::vector<const FixesResult*> fixes_of(const std::vector<const RecordingResult*>& results);

// The report `pedonav eval --json` writes: mode, summary, summary_by_set, summary_by_placement
// and recordings, with the field names of ../shared/DESIGN.md; under a fixes protocol each
// summary also has add_fixes_summary's fields and each recording its "fixes".
nlohmann::json eval_to_json(const std::vector<RecordingResult>& results, const std::string& mode,
                            const std::string& manifest_path, double elapsed_s);

// `pedonav eval --markdown`: the per-set table, then one row per recording.
std::string eval_to_markdown(const std::vector<RecordingResult>& results, const std::string& mode,
                             const std::string& manifest_path);

}  // namespace pedonav::eval

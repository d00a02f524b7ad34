#pragma once

#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

namespace pedonav::server {

// `pedonav eval`: every recording of a manifest through the pipeline, compared with its truth
// (eval/eval_report.h). Prints one line per recording and the summary; --json and --markdown write
// the reports to files ("-" for stdout instead of the text). A recording that fails to import is
// reported and counted; the exit code is non-zero only for a bad manifest or an unwritable report,
// with --strict when a recording failed, or against --baseline when accuracy regressed.
struct EvalOptions {
  std::string manifest_path;
  std::string mode = "default";
  std::optional<double> step_length_m;
  std::optional<double> magnetic_heading_s;  // AttitudeSettings::magnetic_correction_s
  std::string json_path;
  std::string markdown_path;
  bool strict = false;
  // A JSON file of recorded summaries by mode ({"default": summary, "paper": summary}, the
  // "summary" objects of --json): exit 3 when any median or p90 is worse, or more recordings
  // fail. The regression gate CI runs. With --cross-validate the summary recorded under
  // "cross_validated" is compared.
  std::string baseline_path;
  // Leave-one-set-out (eval/cross_validation.h): every recording scored with the default mode's
  // constants fitted on the other sets; prints each fold's fit and the fit on all sets.
  bool cross_validate = false;
  std::string length_model = "weinberg";  // the family --cross-validate fits: constant, cadence
  // "adaptive_steps.k_sigma=0.3,0.4": the values --cross-validate tries for that knob instead of
  // its default grid (one value fixes it).
  std::vector<std::string> grids;
  // Score each recording as if its phone gave linear acceleration (gravity removed by a low-pass,
  // then put back by formats::restore_gravity): what an "Acceleration (without g)" export gives.
  bool linear_acceleration = false;
  // "every=2,noise=1,outliers=0.1" (eval/fixes_protocol.h): some reference positions given as
  // fixes, the others scored on the fixes estimator's tracks and three baselines. With --baseline,
  // the file holds entries by protocol ({"every=2": ...}, docs/fixes_baseline.json).
  std::string fixes;
  std::string fix_filter;  // "NAME=VALUE,...": other filter settings (apply_fix_filter_overrides)
};

int run_eval(const EvalOptions& options, std::ostream& out, std::ostream& err);

}  // namespace pedonav::server

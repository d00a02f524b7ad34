#include "server/eval_command.h"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <optional>
#include <ostream>
#include <sstream>
#include <vector>

#include "core/pipeline.h"
#include "eval/baseline.h"
#include "eval/cross_validation.h"
#include "eval/eval_report.h"
#include "eval/fixes_baseline.h"
#include "eval/manifest.h"
#include "formats/import_error.h"
#include "formats/importers.h"
#include "formats/linear_acceleration.h"
#include "formats/text_fields.h"

namespace pedonav::server {
namespace {

std::string stats_text(const eval::Statistics& stats) {
  if (stats.n == 0) return "none";
  return "median " + formats::format_number("%.2f", stats.median) + ", p90 " +
         formats::format_number("%.2f", stats.p90) + ", max " +
         formats::format_number("%.2f", stats.max) + " (n " + std::to_string(stats.n) + ")";
}

void print_result(const eval::RecordingResult& result, std::ostream& out) {
  out << result.id << ": ";
  if (result.error) {
    out << "FAILED: " << *result.error << "\n";
    return;
  }
  out << result.steps << " steps";
  if (result.truth.steps) {
    out << " (truth " << *result.truth.steps << ", "
        << formats::format_number("%+.1f", *result.steps_error_pct) << " %)";
  }
  out << ", " << formats::format_number("%.1f", result.distance_m) << " m";
  if (result.distance_error_pct) {
    out << " (truth " << formats::format_number("%.1f", *result.truth.distance_m) << ", "
        << formats::format_number("%+.1f", *result.distance_error_pct) << " %)";
  }
  if (result.reference) {
    out << ", reference error " << formats::format_number("%.2f", result.reference->mean_m) << " m";
    if (result.reference_error_pct_of_distance) {
      out << " (" << formats::format_number("%.1f", *result.reference_error_pct_of_distance)
          << " % of distance)";
    }
  }
  out << "\n";
}

// Writes text to path ("-": out); false with a message on err when it cannot.
bool write_report(const std::string& path, const std::string& text, std::ostream& out,
                  std::ostream& err) {
  if (path == "-") {
    out << text;
    return true;
  }
  std::ofstream file(path);
  file << text;
  if (!file.flush()) {
    err << "pedonav: error: cannot write " << path << "\n";
    return false;
  }
  return true;
}

// Applies "NAME=V1,V2,..." to the knob of that name; false with a message when it cannot.
bool apply_grid(const std::string& grid, std::vector<eval::Knob>& knobs, std::ostream& err) {
  const std::size_t equals = grid.find('=');
  const std::string name = grid.substr(0, equals);
  const auto knob = std::find_if(knobs.begin(), knobs.end(),
                                 [&name](const eval::Knob& k) { return k.name == name; });
  if (knob == knobs.end()) {
    err << "pedonav: error: --grid " << grid << ": no knob '" << name << "'; the knobs are";
    for (const eval::Knob& k : knobs) err << " " << k.name;
    err << "\n";
    return false;
  }
  std::vector<double> values;
  if (equals != std::string::npos) {
    std::stringstream list(grid.substr(equals + 1));
    for (std::string item; std::getline(list, item, ',');) {
      double value = 0.0;
      if (formats::parse_double(item, value) != formats::NumberStatus::kOk) {
        err << "pedonav: error: --grid " << grid << ": '" << item << "' is not a number\n";
        return false;
      }
      values.push_back(value);
    }
  }
  if (values.empty()) {
    err << "pedonav: error: --grid " << grid << ": expected NAME=V1,V2,...\n";
    return false;
  }
  knob->values = values;
  return true;
}

// The recording as a linear-acceleration sensor would have given it, through the importers' path
// back to acceleration with gravity.
eval::RecordingResult evaluate_as_linear(const eval::ManifestRecording& recording,
                                         const core::PipelineSettings& settings) {
  formats::Recording imported;
  try {
    imported = formats::import_recording(recording.request);
  } catch (const std::exception&) {
    return eval::evaluate_recording(recording, settings);  // reports the import's error
  }
  std::vector<std::size_t> at;
  std::vector<core::Sample> accelerometer;
  for (std::size_t i = 0; i < imported.samples.size(); ++i) {
    if (imported.samples[i].sensor != core::Sensor::kAccelerometer) continue;
    at.push_back(i);
    accelerometer.push_back(imported.samples[i]);
  }
  const std::vector<core::Sample> restored =
      formats::restore_gravity(formats::remove_gravity(accelerometer));
  for (std::size_t k = 0; k < at.size(); ++k) imported.samples[at[k]] = restored[k];
  return eval::evaluate_imported(recording, imported, settings);
}

std::string metres_text(const eval::Statistics& stats) {
  if (stats.n == 0) return "none";
  return "median " + formats::format_number("%.2f", stats.median) + " m, p90 " +
         formats::format_number("%.2f", stats.p90) + " m, max " +
         formats::format_number("%.2f", stats.max) + " m (n " + std::to_string(stats.n) + ")";
}

void print_fixes(const eval::FixesResult& fixes, std::ostream& out) {
  const eval::FixesSummary one = eval::summarize_fixes({&fixes});
  out << "  fixes: " << fixes.given << " given (" << fixes.used << " used, " << fixes.rejected
      << " rejected, " << fixes.given - fixes.used - fixes.rejected << " not placed), "
      << fixes.held_out << " held out; smoothed " << metres_text(one.smoothed) << "; rubber band "
      << metres_text(one.rubber_band) << "\n";
}

void print_fixes_summary(const eval::FixesSummary& summary, const std::string& protocol,
                         std::ostream& out) {
  out << "held-out error, fixes " << protocol << ": " << summary.used << " fixes used, "
      << summary.rejected << " rejected, " << summary.given - summary.used - summary.rejected
      << " not placed (before the filter could start)\n"
      << "  smoothed:                  " << metres_text(summary.smoothed) << "\n"
      << "  filtered (causal):         " << metres_text(summary.filtered) << ", "
      << summary.unplaced_filtered << " points unplaced (before the second fix)\n"
      << "  baseline interpolation:    " << metres_text(summary.interpolation) << "\n"
      << "  baseline dead reckoning:   " << metres_text(summary.dead_reckoning) << "\n"
      << "  baseline rubber band:      " << metres_text(summary.rubber_band) << "\n";
}

// The fixes run of --fixes and --fix-filter; false with a message when either is wrong.
bool fixes_run(const EvalOptions& options, eval::FixesRun& run, std::ostream& err) {
  try {
    run.protocol = eval::parse_fix_protocol(options.fixes);
    eval::apply_fix_filter_overrides(options.fix_filter, run.settings, run.protocol);
  } catch (const std::invalid_argument& error) {
    err << "pedonav: error: --fixes " << options.fixes
        << (options.fix_filter.empty() ? "" : " --fix-filter " + options.fix_filter) << ": "
        << error.what() << "\n";
    return false;
  }
  return true;
}

eval::LengthFamily length_family(const std::string& name) {
  if (name == "constant") return eval::LengthFamily::kConstant;
  if (name == "cadence") return eval::LengthFamily::kCadence;
  return eval::LengthFamily::kWeinberg;
}

}  // namespace

int run_eval(const EvalOptions& options, std::ostream& out, std::ostream& err) {
  const auto started = std::chrono::steady_clock::now();
  eval::Manifest manifest;
  try {
    manifest = eval::read_manifest(options.manifest_path);
  } catch (const formats::ImportError& error) {
    err << "pedonav: error: " << error.what() << "\n";
    return 2;
  }
  for (const std::string& warning : manifest.warnings) {
    err << "pedonav eval: warning: " << options.manifest_path << ": " << warning << "\n";
  }
  core::PipelineSettings settings = core::settings_for(*core::parse_mode(options.mode));
  if (options.step_length_m) core::set_constant_step_length(settings, *options.step_length_m);
  if (options.magnetic_heading_s) {
    settings.attitude.magnetic_correction_s = *options.magnetic_heading_s;
  }
  if (options.linear_acceleration && (options.cross_validate || !options.baseline_path.empty())) {
    err << "pedonav: error: --linear-acceleration measures what linear acceleration loses; it "
           "takes neither --cross-validate nor --baseline (the baseline is of the real sensors)\n";
    return 2;
  }
  if (options.magnetic_heading_s && !options.baseline_path.empty()) {
    err << "pedonav: error: --baseline holds the figures without --magnetic-heading; compare a "
           "magnetic run with another one instead\n";
    return 2;
  }
  if (options.cross_validate && (options.mode != "default" || options.step_length_m)) {
    err << "pedonav: error: --cross-validate fits the default mode's constants; it takes neither "
           "--mode paper nor --step-length\n";
    return 2;
  }

  std::optional<eval::FixesRun> fixes;
  if (!options.fixes.empty() || !options.fix_filter.empty()) {
    if (options.cross_validate || options.linear_acceleration || options.fixes.empty()) {
      err << "pedonav: error: --fixes scores the fixes estimator on the recordings as they are; "
             "it takes neither --cross-validate nor --linear-acceleration, and --fix-filter "
             "needs it\n";
      return 2;
    }
    if (!fixes_run(options, fixes.emplace(), err)) return 2;
  }

  const bool text = options.json_path != "-" && options.markdown_path != "-";
  std::vector<eval::RecordingResult> results;
  std::optional<eval::CrossValidation> validation;
  eval::CrossValidationOptions validation_options;
  if (options.cross_validate) {
    validation_options.length = length_family(options.length_model);
    for (const std::string& grid : options.grids) {
      if (!apply_grid(grid, validation_options.knobs, err)) return 2;
    }
    validation = eval::cross_validate(manifest, settings, validation_options);
    results = validation->results;
    if (text) {
      for (const eval::RecordingResult& result : results) print_result(result, out);
      for (const eval::Fit& fold : validation->folds) {
        out << "without " << fold.held_out_set << ": "
            << eval::describe_fit(fold, validation_options) << "\n";
      }
      out << "on all sets: " << eval::describe_fit(validation->all_sets, validation_options)
          << "\n";
    }
  } else {
    for (const eval::ManifestRecording& recording : manifest.recordings) {
      results.push_back(
          options.linear_acceleration
              ? evaluate_as_linear(recording, settings)
              : eval::evaluate_recording(recording, settings, fixes ? &*fixes : nullptr));
      if (text) print_result(results.back(), out);
      if (text && results.back().fixes) print_fixes(*results.back().fixes, out);
    }
  }
  const double elapsed_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();

  std::vector<const eval::RecordingResult*> all;
  for (const eval::RecordingResult& result : results) all.push_back(&result);
  const eval::EvalSummary summary = eval::summarize(all);
  const eval::FixesSummary fixes_summary = eval::summarize_fixes(eval::fixes_of(all));
  if (text) {
    out << "summary, mode " << options.mode
        << (options.cross_validate ? ", out of set (leave one set out)" : "")
        << (options.linear_acceleration ? ", from linear acceleration" : "") << ": "
        << summary.recordings << " recordings, " << summary.failed << " failed, "
        << formats::format_number("%.1f", elapsed_s) << " s\n"
        << "  steps |error| %:        " << stats_text(summary.steps_abs_error_pct) << "\n"
        << "  distance |error| %:     " << stats_text(summary.distance_abs_error_pct) << "\n"
        << "  reference error % dist: " << stats_text(summary.reference_error_pct_of_distance)
        << "\n";
    if (fixes) print_fixes_summary(fixes_summary, options.fixes, out);
  }
  bool written = true;
  if (!options.json_path.empty()) {
    nlohmann::json report =
        eval::eval_to_json(results, options.mode, options.manifest_path, elapsed_s);
    if (!manifest.warnings.empty()) report["manifest_warnings"] = manifest.warnings;
    if (options.linear_acceleration) report["linear_acceleration"] = true;
    if (validation) {
      report["cross_validation"] = eval::cross_validation_to_json(*validation, validation_options);
    }
    report["baseline"] = eval::baseline_entry(summary, results);  // what --baseline compares
    if (fixes) {
      report["fixes_protocol"] = options.fixes;
      if (!options.fix_filter.empty()) report["fix_filter"] = options.fix_filter;
      report["fixes_baseline"] = eval::fixes_baseline_entry(fixes_summary, results);
    }
    written = write_report(options.json_path, report.dump(1) + "\n", out, err) && written;
  }
  if (!options.markdown_path.empty()) {
    written = write_report(options.markdown_path,
                           eval::eval_to_markdown(results, options.mode, options.manifest_path),
                           out, err) &&
              written;
  }
  if (!written) return 1;
  if (!options.baseline_path.empty()) {
    const std::string key = fixes                    ? options.fixes
                            : options.cross_validate ? "cross_validated"
                                                     : options.mode;
    std::vector<std::string> worse;
    try {
      std::ifstream file(options.baseline_path);
      if (!file) throw std::invalid_argument("cannot be read");
      const nlohmann::json baseline = nlohmann::json::parse(file);
      if (!baseline.contains(key)) throw std::invalid_argument("no entry \"" + key + "\"");
      worse = fixes ? eval::fixes_regressions(fixes_summary, results, baseline[key])
                    : eval::regressions(summary, results, baseline[key]);
    } catch (const std::exception& error) {  // unreadable, not JSON, or not a baseline
      err << "pedonav: error: --baseline " << options.baseline_path << ": " << error.what() << "\n";
      return 2;
    }
    for (const std::string& line : worse) err << "regression: " << line << "\n";
    if (!worse.empty()) return 3;
    if (text) out << "no regression against " << options.baseline_path << "\n";
  }
  return options.strict && summary.failed > 0 ? 1 : 0;
}

}  // namespace pedonav::server

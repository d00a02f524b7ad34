#include "eval/eval_report.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "formats/import_error.h"
#include "formats/recording_json.h"
#include "formats/text_fields.h"

namespace pedonav::eval {
namespace {

using nlohmann::json;

std::int64_t seconds_to_ns(double seconds) { return std::llround(seconds * core::kNsPerS); }

double error_pct(double value, double truth) { return (value - truth) / truth * 100.0; }

json optional_json(const std::optional<double>& value) {
  return value ? json(*value) : json(nullptr);
}

json statistics_json(const Statistics& stats) {
  if (stats.n == 0) return {{"n", 0}, {"median", nullptr}, {"p90", nullptr}, {"max", nullptr}};
  return {{"n", stats.n}, {"median", stats.median}, {"p90", stats.p90}, {"max", stats.max}};
}

}  // namespace

json summary_to_json(const EvalSummary& summary) {
  return {{"recordings", summary.recordings},
          {"failed", summary.failed},
          {"steps_abs_error_pct", statistics_json(summary.steps_abs_error_pct)},
          {"distance_abs_error_pct", statistics_json(summary.distance_abs_error_pct)},
          {"reference_error_pct_of_distance",
           statistics_json(summary.reference_error_pct_of_distance)}};
}

namespace {

json truth_json(const Truth& truth) {
  json out = json::object();
  if (truth.steps) out["steps"] = *truth.steps;
  const std::pair<const char*, const std::optional<double>*> numbers[] = {
      {"distance_m", &truth.distance_m},         {"mean_step_length_m", &truth.mean_step_length_m},
      {"start_to_end_m", &truth.start_to_end_m}, {"duration_s", &truth.duration_s},
      {"walk_start_s", &truth.walk_start_s},     {"walk_end_s", &truth.walk_end_s}};
  for (const auto& [name, value] : numbers) {
    if (*value) out[name] = **value;
  }
  if (truth.reference_points) out["reference_points"] = *truth.reference_points;
  return out;
}

json result_json(const RecordingResult& result) {
  json out = {{"id", result.id},
              {"set", result.set},
              {"placement", result.placement},
              {"format", result.format}};
  if (result.error) {
    out["status"] = "failed";
    out["error"] = *result.error;
    return out;
  }
  const Truth& truth = result.truth;
  out["status"] = "ok";
  out["steps"] = result.steps;
  out["distance_m"] = result.distance_m;
  out["steps_total"] = result.steps_total;
  out["heading_available"] = result.heading_available;
  out["span"] = {{"basis", result.span_basis},
                 {"start_s", result.span_start_s},
                 {"end_s", result.span_end_s},
                 {"duration_s", result.span_end_s - result.span_start_s}};
  out["truth_steps"] = truth.steps ? json(*truth.steps) : json(nullptr);
  out["truth_distance_m"] = optional_json(truth.distance_m);
  out["steps_error_pct"] = optional_json(result.steps_error_pct);
  out["distance_error_pct"] = optional_json(result.distance_error_pct);
  if (result.reference) {
    out["reference_error_m"] = result.reference->mean_m;
    out["reference_error_max_m"] = result.reference->max_m;
    out["reference_errors_m"] = result.reference->errors_m;
    out["reference_heading_segment"] = result.reference->heading_segment;
    out["reference_distance_m"] = result.reference_distance_m;
  } else {
    out["reference_error_m"] = nullptr;
  }
  out["reference_error_pct_of_distance"] = optional_json(result.reference_error_pct_of_distance);
  if (result.fixes) out["fixes"] = fixes_result_json(*result.fixes);
  out["truth"] = truth_json(truth);
  out["notes"] = result.notes;
  out["import"] = formats::import_report_to_json(result.import);
  return out;
}

std::string cell(const Statistics& stats) {
  if (stats.n == 0) return "–";
  return formats::format_number("%.1f", stats.median) + " / " +
         formats::format_number("%.1f", stats.p90) + " / " +
         formats::format_number("%.1f", stats.max) + " (" + std::to_string(stats.n) + ")";
}

std::string optional_cell(const std::optional<double>& value, const char* spec) {
  return value ? formats::format_number(spec, *value) : "–";
}

std::map<std::string, std::vector<const RecordingResult*>> group_by(
    const std::vector<RecordingResult>& results, std::string RecordingResult::*key) {
  std::map<std::string, std::vector<const RecordingResult*>> groups;
  for (const RecordingResult& result : results) groups[result.*key].push_back(&result);
  return groups;
}

std::vector<const RecordingResult*> pointers(const std::vector<RecordingResult>& results) {
  std::vector<const RecordingResult*> all;
  for (const RecordingResult& result : results) all.push_back(&result);
  return all;
}

}  // namespace

namespace {

RecordingResult result_header(const ManifestRecording& recording) {
  RecordingResult result;
  result.id = recording.id;
  result.set = recording.set;
  result.placement = recording.placement;
  result.format = std::string(formats::format_name(recording.request.format));
  result.truth = recording.truth;
  return result;
}

}  // namespace

RecordingResult evaluate_recording(const ManifestRecording& recording,
                                   const core::PipelineSettings& settings, const FixesRun* fixes) {
  formats::Recording imported;
  try {
    imported = formats::import_recording(recording.request);
  } catch (const std::exception& error) {  // ImportError, or a failure to allocate
    RecordingResult result = result_header(recording);
    result.error = error.what();
    return result;
  }
  return evaluate_imported(recording, imported, settings, fixes);
}

RecordingResult evaluate_imported(const ManifestRecording& recording,
                                  const formats::Recording& imported,
                                  const core::PipelineSettings& settings, const FixesRun* fixes) {
  RecordingResult result = result_header(recording);
  result.import = imported.report;

  core::PipelineSettings run_settings = settings;
  run_settings.merge.expected_sensors = 1u << static_cast<unsigned>(core::Sensor::kAccelerometer);
  if (imported.has(core::Sensor::kGyroscope)) {
    run_settings.merge.expected_sensors |= 1u << static_cast<unsigned>(core::Sensor::kGyroscope);
  }
  core::Pipeline pipeline(run_settings);
  pipeline.add(imported.samples);
  pipeline.finish();
  const std::vector<core::Step>& steps = pipeline.steps();
  result.heading_available = pipeline.summary().heading_available;
  result.steps_total = steps.size();

  const Truth& truth = recording.truth;
  // The file's own reference positions (ilc, ipin), else the manifest's list (csv).
  const std::vector<formats::ReferencePosition>& reference =
      imported.reference.empty() ? truth.reference_positions : imported.reference;
  std::int64_t start_ns = imported.report.first_t_ns;
  std::int64_t end_ns = imported.report.last_t_ns;
  if (truth.walk_start_s || truth.walk_end_s) {
    if (truth.walk_start_s) start_ns = seconds_to_ns(*truth.walk_start_s);
    if (truth.walk_end_s) end_ns = seconds_to_ns(*truth.walk_end_s);
    result.span_basis = "truth walk_start_s to walk_end_s";
  } else if (reference.size() >= 2) {
    start_ns = reference.front().t_ns;
    end_ns = reference.back().t_ns;
    result.span_basis = "first to last reference position";
  } else {
    result.span_basis = "whole recording";
  }
  result.span_start_s = core::ns_to_s(start_ns - imported.report.first_t_ns);
  result.span_end_s = core::ns_to_s(end_ns - imported.report.first_t_ns);
  for (const core::Step& step : steps) {
    if (step.t_ns < start_ns || step.t_ns > end_ns) continue;
    ++result.steps;
    result.distance_m += step.length_m;
  }
  if (truth.steps && *truth.steps > 0) {
    result.steps_error_pct =
        error_pct(static_cast<double>(result.steps), static_cast<double>(*truth.steps));
  }
  if (truth.distance_m) result.distance_error_pct = error_pct(result.distance_m, *truth.distance_m);

  if (truth.reference_points && *truth.reference_points != reference.size()) {
    result.notes.push_back("the manifest expects " + std::to_string(*truth.reference_points) +
                           " reference positions; there are " + std::to_string(reference.size()));
  }
  if (reference.size() >= 2) {
    result.reference = reference_errors(steps, reference);
    result.reference_distance_m = truth.distance_m.value_or(path_length_m(reference));
    if (!result.reference) {
      result.notes.push_back(
          "reference positions not compared: the track moves less than 1 m between them, so its "
          "initial heading cannot be aligned");
    } else if (result.reference_distance_m > 0.0) {
      result.reference_error_pct_of_distance =
          result.reference->mean_m / result.reference_distance_m * 100.0;
    }
    if (!result.heading_available) {
      result.notes.push_back("no gyroscope: the track is a straight line");
    }
    if (fixes) {
      result.fixes =
          evaluate_fixes(steps, reference, fixes->protocol, recording.id, fixes->settings);
    }
  }
  return result;
}

EvalSummary summarize(const std::vector<const RecordingResult*>& results) {
  EvalSummary summary;
  std::vector<double> steps;
  std::vector<double> distance;
  std::vector<double> reference;
  for (const RecordingResult* result : results) {
    ++summary.recordings;
    if (result->error) {
      ++summary.failed;
      continue;
    }
    if (result->steps_error_pct) steps.push_back(std::abs(*result->steps_error_pct));
    if (result->distance_error_pct) distance.push_back(std::abs(*result->distance_error_pct));
    if (result->reference_error_pct_of_distance) {
      reference.push_back(*result->reference_error_pct_of_distance);
    }
  }
  summary.steps_abs_error_pct = statistics(std::move(steps));
  summary.distance_abs_error_pct = statistics(std::move(distance));
  summary.reference_error_pct_of_distance = statistics(std::move(reference));
  return summary;
}

std::vector<const FixesResult*> fixes_of(const std::vector<const RecordingResult*>& results) {
  std::vector<const FixesResult*> out;
  for (const RecordingResult* result : results) {
    if (result->fixes) out.push_back(&*result->fixes);
  }
  return out;
}

json eval_to_json(const std::vector<RecordingResult>& results, const std::string& mode,
                  const std::string& manifest_path, double elapsed_s) {
  const bool with_fixes = std::any_of(results.begin(), results.end(),
                                      [](const RecordingResult& r) { return r.fixes.has_value(); });
  const auto group_summary = [with_fixes](const std::vector<const RecordingResult*>& group) {
    json out = summary_to_json(summarize(group));
    if (with_fixes) add_fixes_summary(summarize_fixes(fixes_of(group)), out);
    return out;
  };
  json by_set = json::object();
  for (const auto& [set, group] : group_by(results, &RecordingResult::set)) {
    by_set[set] = group_summary(group);
  }
  json by_placement = json::object();
  for (const auto& [placement, group] : group_by(results, &RecordingResult::placement)) {
    by_placement[placement] = group_summary(group);
  }
  json recordings = json::array();
  for (const RecordingResult& result : results) recordings.push_back(result_json(result));
  return {{"manifest", manifest_path}, {"mode", mode},
          {"elapsed_s", elapsed_s},    {"summary", group_summary(pointers(results))},
          {"summary_by_set", by_set},  {"summary_by_placement", by_placement},
          {"recordings", recordings}};
}

std::string eval_to_markdown(const std::vector<RecordingResult>& results, const std::string& mode,
                             const std::string& manifest_path) {
  const EvalSummary all = summarize(pointers(results));
  std::ostringstream out;
  out << "# pedonav eval, mode " << mode << "\n\n"
      << all.recordings << " recordings from `" << manifest_path << "`, " << all.failed
      << " failed to import. Absolute errors in %, as median / p90 / max (n): steps and distance "
         "against the truth over the span evaluated, and the mean position error at the "
         "reference points (after aligning the start and the initial heading) as a percentage "
         "of the distance walked.\n\n"
      << "| set | recordings | failed | steps error % | distance error % | reference error % of "
         "distance |\n|---|---:|---:|---|---|---|\n";
  const auto row = [&out](const std::string& name, const EvalSummary& summary) {
    out << "| " << name << " | " << summary.recordings << " | " << summary.failed << " | "
        << cell(summary.steps_abs_error_pct) << " | " << cell(summary.distance_abs_error_pct)
        << " | " << cell(summary.reference_error_pct_of_distance) << " |\n";
  };
  for (const auto& [set, group] : group_by(results, &RecordingResult::set)) {
    row(set, summarize(group));
  }
  row("**all**", all);
  out << "\n| recording | placement | steps (truth) | steps error % | distance m (truth) | "
         "distance error % | reference error m (% of distance) |\n"
         "|---|---|---:|---:|---:|---:|---:|\n";
  for (const RecordingResult& result : results) {
    out << "| " << result.id << " | " << result.placement << " | ";
    if (result.error) {
      out << "failed: " << *result.error << " | | | | |\n";
      continue;
    }
    const Truth& truth = result.truth;
    out << result.steps << (truth.steps ? " (" + std::to_string(*truth.steps) + ")" : "") << " | "
        << optional_cell(result.steps_error_pct, "%+.1f") << " | "
        << formats::format_number("%.1f", result.distance_m)
        << (truth.distance_m ? " (" + formats::format_number("%.1f", *truth.distance_m) + ")" : "")
        << " | " << optional_cell(result.distance_error_pct, "%+.1f") << " | "
        << (result.reference
                ? formats::format_number("%.2f", result.reference->mean_m) + " (" +
                      optional_cell(result.reference_error_pct_of_distance, "%.1f") + ")"
                : "–")
        << " |\n";
  }
  return out.str();
}

}  // namespace pedonav::eval

#include "eval/baseline.h"

#include <cmath>
#include <map>
#include <optional>
#include <stdexcept>

#include "formats/text_fields.h"

namespace pedonav::eval {
namespace {

using nlohmann::json;

constexpr double kRoundingPct = 0.005;  // the report prints two decimals: not a margin

struct Metric {
  const char* summary_name;  // in the summary
  const char* short_name;    // in per_recording
};
constexpr Metric kMetrics[] = {{"steps_abs_error_pct", "steps"},
                               {"distance_abs_error_pct", "distance"},
                               {"reference_error_pct_of_distance", "reference"}};

std::optional<double> abs_error(const RecordingResult& result, const std::string& metric) {
  const std::optional<double>& value = metric == "steps" ? result.steps_error_pct
                                       : metric == "distance"
                                           ? result.distance_error_pct
                                           : result.reference_error_pct_of_distance;
  if (!value) return std::nullopt;
  return std::abs(*value);
}

const Statistics& statistics_of(const EvalSummary& summary, const std::string& name) {
  if (name == "steps_abs_error_pct") return summary.steps_abs_error_pct;
  if (name == "distance_abs_error_pct") return summary.distance_abs_error_pct;
  return summary.reference_error_pct_of_distance;
}

// The field at `path` of `object`, which must exist and hold a number (or, with `nullable`, null).
std::optional<double> number_at(const json& object, const std::string& key, const std::string& path,
                                bool nullable = false) {
  if (!object.is_object() || !object.contains(key)) {
    throw std::invalid_argument(path + "/" + key + ": missing");
  }
  const json& value = object[key];
  if (value.is_null() && nullable) return std::nullopt;
  if (!value.is_number()) throw std::invalid_argument(path + "/" + key + ": expected a number");
  return value.get<double>();
}

std::string pct(double value) { return formats::format_number("%.2f", value) + " %"; }

void compare_summary(const EvalSummary& summary, const json& recorded,
                     std::vector<std::string>& out) {
  for (const Metric& metric : kMetrics) {
    const std::string path = std::string("/") + metric.summary_name;
    if (!recorded.contains(metric.summary_name)) throw std::invalid_argument(path + ": missing");
    const json& before = recorded[metric.summary_name];
    const Statistics& now = statistics_of(summary, metric.summary_name);
    const auto n = number_at(before, "n", path);
    if (static_cast<double>(now.n) < *n) {
      out.push_back(std::string(metric.summary_name) + " measured on " + std::to_string(now.n) +
                    " recordings, recorded on " + formats::format_number("%.0f", *n));
    }
    for (const auto& [field, value] :
         {std::pair{"median", now.median}, std::pair{"p90", now.p90}, std::pair{"max", now.max}}) {
      const std::optional<double> was = number_at(before, field, path, true);
      if (was && now.n > 0 && value > *was + kRoundingPct) {
        out.push_back(std::string(metric.summary_name) + " " + field + " " + pct(value) +
                      " > recorded " + pct(*was));
      }
    }
  }
  const auto failed = number_at(recorded, "failed", "");
  if (static_cast<double>(summary.failed) > *failed) {
    out.push_back(std::to_string(summary.failed) + " recordings failed, recorded " +
                  formats::format_number("%.0f", *failed));
  }
}

}  // namespace

json baseline_entry(const EvalSummary& summary, const std::vector<RecordingResult>& results) {
  json entry = summary_to_json(summary);
  json per_recording = json::object();
  for (const RecordingResult& result : results) {
    json errors = json::object();
    if (result.error) {
      errors["failed"] = true;
    } else {
      for (const Metric& metric : kMetrics) {
        if (const auto value = abs_error(result, metric.short_name)) {
          errors[metric.short_name] = *value;
        }
      }
    }
    per_recording[result.id] = errors;
  }
  entry["per_recording"] = per_recording;
  return entry;
}

std::vector<std::string> regressions(const EvalSummary& summary,
                                     const std::vector<RecordingResult>& results,
                                     const json& recorded) {
  std::vector<std::string> out;
  if (!recorded.is_object()) throw std::invalid_argument(": expected an object");
  compare_summary(summary, recorded, out);
  if (!recorded.contains("per_recording") || !recorded["per_recording"].is_object()) {
    throw std::invalid_argument(
        "/per_recording: missing (a baseline from before the per-recording gate: re-record it with "
        "scripts/accuracy-report.sh)");
  }
  std::map<std::string, const RecordingResult*> by_id;
  for (const RecordingResult& result : results) by_id[result.id] = &result;
  for (const auto& [id, before] : recorded["per_recording"].items()) {
    const std::string path = "/per_recording/" + id;
    const auto found = by_id.find(id);
    if (found == by_id.end()) {
      out.push_back("recording " + id + " was not evaluated");
      continue;
    }
    const RecordingResult& result = *found->second;
    if (before.contains("failed")) continue;  // it failed then; whatever it does now is no worse
    if (result.error) {
      out.push_back("recording " + id + " failed: " + *result.error);
      continue;
    }
    for (const Metric& metric : kMetrics) {
      if (!before.contains(metric.short_name)) continue;
      const double was = *number_at(before, metric.short_name, path);
      const std::optional<double> now = abs_error(result, metric.short_name);
      if (!now) {
        out.push_back("recording " + id + ": " + metric.short_name + " error no longer measured");
      } else if (*now > was + kRecordingTolerancePct) {
        out.push_back("recording " + id + ": " + metric.short_name + " error " + pct(*now) +
                      " > recorded " + pct(was) + " + " + pct(kRecordingTolerancePct));
      }
    }
  }
  return out;
}

}  // namespace pedonav::eval

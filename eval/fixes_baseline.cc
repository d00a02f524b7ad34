#include "eval/fixes_baseline.h"

#include <map>
#include <numeric>
#include <optional>
#include <stdexcept>

#include "formats/text_fields.h"

namespace pedonav::eval {
namespace {

using nlohmann::json;

constexpr double kRoundingM = 0.005;  // the report prints centimetres: not a margin

std::optional<double> mean_error_m(const RecordingResult& result) {
  if (!result.fixes || result.fixes->smoothed_m.empty()) return std::nullopt;
  const std::vector<double>& errors = result.fixes->smoothed_m;
  return std::accumulate(errors.begin(), errors.end(), 0.0) / static_cast<double>(errors.size());
}

json stats_json(const Statistics& stats) {
  return {{"n", stats.n}, {"median", stats.median}, {"p90", stats.p90}, {"max", stats.max}};
}

const json& field(const json& object, const std::string& key, const std::string& path) {
  if (!object.is_object() || !object.contains(key)) {
    throw std::invalid_argument(path + "/" + key + ": missing");
  }
  return object[key];
}

double number(const json& object, const std::string& key, const std::string& path) {
  const json& value = field(object, key, path);
  if (!value.is_number()) throw std::invalid_argument(path + "/" + key + ": expected a number");
  return value.get<double>();
}

std::string metres(double value) { return formats::format_number("%.2f", value) + " m"; }

}  // namespace

json fixes_baseline_entry(const FixesSummary& summary,
                          const std::vector<RecordingResult>& results) {
  json per_recording = json::object();
  for (const RecordingResult& result : results) {
    if (const auto mean = mean_error_m(result)) per_recording[result.id] = *mean;
  }
  return {{"held_out_error_m", stats_json(summary.smoothed)},
          {"held_out_error_m_filtered", stats_json(summary.filtered)},
          {"held_out_unplaced_filtered", summary.unplaced_filtered},
          {"rubber_band", {{"held_out_error_m", stats_json(summary.rubber_band)}}},
          {"per_recording", per_recording}};
}

std::vector<std::string> fixes_regressions(const FixesSummary& summary,
                                           const std::vector<RecordingResult>& results,
                                           const json& recorded) {
  std::vector<std::string> out;
  for (const auto& [name, now] : {std::pair{"held_out_error_m", summary.smoothed},
                                  std::pair{"held_out_error_m_filtered", summary.filtered}}) {
    const std::string path = std::string("/") + name;
    const json& before = field(recorded, name, "");
    if (static_cast<double>(now.n) < number(before, "n", path)) {
      out.push_back(std::string(name) + " measured on " + std::to_string(now.n) +
                    " points, recorded on " +
                    formats::format_number("%.0f", number(before, "n", path)));
    }
    for (const auto& [stat, value] : {std::pair{"median", now.median}, std::pair{"p90", now.p90}}) {
      const double was = number(before, stat, path);
      if (value > was + kRoundingM) {
        out.push_back(std::string(name) + " " + stat + " " + metres(value) + " > recorded " +
                      metres(was));
      }
    }
  }
  const double unplaced = number(recorded, "held_out_unplaced_filtered", "");
  if (static_cast<double>(summary.unplaced_filtered) > unplaced) {
    out.push_back(std::to_string(summary.unplaced_filtered) +
                  " held-out points unplaced by the filtered track, recorded " +
                  formats::format_number("%.0f", unplaced));
  }
  const json& per_recording = field(recorded, "per_recording", "");
  std::map<std::string, const RecordingResult*> by_id;
  for (const RecordingResult& result : results) by_id[result.id] = &result;
  for (const auto& [id, before] : per_recording.items()) {
    if (!before.is_number()) {
      throw std::invalid_argument("/per_recording/" + id + ": expected a number");
    }
    const auto found = by_id.find(id);
    const std::optional<double> now =
        found == by_id.end() ? std::nullopt : mean_error_m(*found->second);
    if (!now) {
      out.push_back("recording " + id + ": held-out error no longer measured");
    } else if (*now > before.get<double>() + kRecordingToleranceM) {
      out.push_back("recording " + id + ": mean held-out error " + metres(*now) + " > recorded " +
                    metres(before.get<double>()) + " + " + metres(kRecordingToleranceM));
    }
  }
  return out;
}

}  // namespace pedonav::eval

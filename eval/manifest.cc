#include "eval/manifest.h"

#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <utility>

#include "core/sample.h"
#include "formats/field_error.h"
#include "formats/import_error.h"
#include "formats/line_reader.h"

namespace pedonav::eval {
namespace {

using nlohmann::json;

std::string join(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& name : names) {
    if (!out.empty()) out += ", ";
    out += name;
  }
  return out;
}

std::string escape_pointer_token(const std::string& key) {
  std::string out;
  for (const char c : key) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

const json& require_object(const json& value, const std::string& pointer) {
  if (!value.is_object()) throw formats::FieldError(pointer, "expected an object");
  return value;
}

std::string require_string(const json& object, const std::string& key, const std::string& pointer) {
  const auto found = object.find(key);
  if (found == object.end())
    throw formats::FieldError(pointer + "/" + key, "required; expected a string");
  if (!found->is_string() || found->get<std::string>().empty()) {
    throw formats::FieldError(pointer + "/" + key, "expected a non-empty string");
  }
  return found->get<std::string>();
}

std::optional<std::string> optional_string(const json& object, const std::string& key,
                                           const std::string& pointer) {
  const auto found = object.find(key);
  if (found == object.end()) return std::nullopt;
  if (!found->is_string()) throw formats::FieldError(pointer + "/" + key, "expected a string");
  return found->get<std::string>();
}

std::optional<std::uint64_t> optional_count(const json& object, const std::string& key,
                                            const std::string& pointer) {
  const auto found = object.find(key);
  if (found == object.end()) return std::nullopt;
  if (!found->is_number_unsigned()) {
    throw formats::FieldError(pointer + "/" + key, "expected a non-negative integer");
  }
  return found->get<std::uint64_t>();
}

std::optional<double> optional_number(const json& object, const std::string& key,
                                      const std::string& pointer, bool positive) {
  const auto found = object.find(key);
  if (found == object.end()) return std::nullopt;
  if (!found->is_number() || (positive && found->get<double>() <= 0.0) ||
      (!positive && found->get<double>() < 0.0)) {
    throw formats::FieldError(pointer + "/" + key, positive ? "expected a positive number"
                                                            : "expected a non-negative number");
  }
  return found->get<double>();
}

// The `files` keys each format reads: required ones first, then optional ones.
struct FileKeys {
  std::vector<std::string> required;
  std::vector<std::string> optional;
};

FileKeys file_keys(formats::Format format) {
  switch (format) {
    case formats::Format::kCsv:
      return {{"accelerometer"}, {"gyroscope"}};
    case formats::Format::kIlc:
    case formats::Format::kIpin:
      return {{"log"}, {}};
    case formats::Format::kSensorLogger:
      return {{"dir"}, {}};
    case formats::Format::kPhyphox:
      return {{}, {"dir", "file"}};
  }
  return {};
}

std::string resolve(const std::filesystem::path& base_dir, const std::string& path) {
  const std::filesystem::path file(path);
  return file.is_absolute() ? path : (base_dir / file).lexically_normal().string();
}

void parse_files(const json& files, const std::string& pointer, const std::filesystem::path& base,
                 formats::ImportRequest& request) {
  require_object(files, pointer);
  const FileKeys keys = file_keys(request.format);
  std::vector<std::string> allowed = keys.required;
  allowed.insert(allowed.end(), keys.optional.begin(), keys.optional.end());
  std::map<std::string, std::string> paths;
  for (const auto& [key, value] : files.items()) {
    const std::string item = pointer + "/" + escape_pointer_token(key);
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
      throw formats::FieldError(item, "not read by format " +
                                          std::string(formats::format_name(request.format)) +
                                          "; expected " + join(allowed));
    }
    if (!value.is_string() || value.get<std::string>().empty()) {
      throw formats::FieldError(item, "expected a path (a non-empty string)");
    }
    paths[key] = resolve(base, value.get<std::string>());
  }
  for (const std::string& key : keys.required) {
    if (!paths.contains(key))
      throw formats::FieldError(pointer + "/" + key, "required; expected a path");
  }
  if (request.format == formats::Format::kPhyphox && paths.size() != 1) {
    throw formats::FieldError(pointer,
                              "expected exactly one of dir (folder or ZIP) or file (one CSV)");
  }
  if (request.format == formats::Format::kCsv) {
    request.accelerometer = paths["accelerometer"];
    if (paths.contains("gyroscope")) request.gyroscope = paths["gyroscope"];
  } else {
    request.input = paths.begin()->second;
  }
}

void parse_options(const json& options, const std::string& pointer,
                   formats::ImportRequest& request) {
  require_object(options, pointer);
  if (request.format != formats::Format::kCsv) {
    if (!options.empty()) {
      throw formats::FieldError(pointer + "/" + escape_pointer_token(options.begin().key()),
                                "options apply to format csv only");
    }
    return;
  }
  std::optional<std::string> gyroscope_columns;
  for (const auto& [key, value] : options.items()) {
    const std::string item = pointer + "/" + escape_pointer_token(key);
    if (key == "columns" || key == "gyroscope_columns") {
      if (!value.is_string())
        throw formats::FieldError(item, "expected a string such as \"t,_,x,y,z\"");
      if (key == "columns") {
        request.accelerometer_options.columns = value.get<std::string>();
      } else {
        gyroscope_columns = value.get<std::string>();
      }
    } else if (key == "time_unit") {
      const std::optional<formats::TimeUnit> unit =
          value.is_string() ? formats::parse_time_unit(value.get<std::string>()) : std::nullopt;
      if (!unit) throw formats::FieldError(item, "expected one of \"s\", \"ms\", \"us\", \"ns\"");
      request.accelerometer_options.time_unit = unit;
    } else if (key == "skip_lines") {
      if (!value.is_number_unsigned())
        throw formats::FieldError(item, "expected a non-negative integer");
      request.accelerometer_options.skip_lines = value.get<std::size_t>();
    } else {
      throw formats::FieldError(item,
                                "unknown option; expected columns, gyroscope_columns, time_unit or "
                                "skip_lines");
    }
  }
  request.gyroscope_options = request.accelerometer_options;
  if (gyroscope_columns) request.gyroscope_options.columns = *gyroscope_columns;
}

constexpr double kMaxReferenceTimeS = 9e9;  // an int64 of nanoseconds holds ±9.2e9 s

// `reference_positions` as a list of {"t_s", "x_m", "y_m"}; a string describes positions the
// file itself holds (ilc, ipin) and gives none here.
std::vector<formats::ReferencePosition> parse_reference_positions(const json& truth,
                                                                  const std::string& pointer) {
  const auto found = truth.find("reference_positions");
  if (found == truth.end() || found->is_string()) return {};
  const std::string list_pointer = pointer + "/reference_positions";
  if (!found->is_array()) {
    throw formats::FieldError(list_pointer,
                              "expected a list of {t_s, x_m, y_m} or a description (a string)");
  }
  std::vector<formats::ReferencePosition> positions;
  for (std::size_t i = 0; i < found->size(); ++i) {
    const std::string item = list_pointer + "/" + std::to_string(i);
    const json& entry = require_object((*found)[i], item);
    const auto number = [&](const char* key) {
      const auto value = entry.find(key);
      if (value == entry.end() || !value->is_number()) {
        throw formats::FieldError(item + "/" + key, "required; expected a number");
      }
      return value->get<double>();
    };
    formats::ReferencePosition position;
    const double t_s = number("t_s");
    if (std::abs(t_s) > kMaxReferenceTimeS) {
      throw formats::FieldError(item + "/t_s", "expected a time within ±9e9 s");
    }
    position.t_ns = std::llround(t_s * core::kNsPerS);
    position.position_m = {number("x_m"), number("y_m")};
    if (!positions.empty() && position.t_ns < positions.back().t_ns) {
      throw formats::FieldError(item + "/t_s", "expected a time at or after the previous one");
    }
    positions.push_back(position);
  }
  return positions;
}

// The truth fields eval/manifest.schema.json lists.
const std::set<std::string>& schema_truth_fields() {
  static const std::set<std::string> fields = [] {
    std::set<std::string> names;
    const json schema = json::parse(manifest_schema());
    for (const auto& [name, value] : schema.at("$defs").at("truth").at("properties").items()) {
      names.insert(name);
    }
    return names;
  }();
  return fields;
}

Truth parse_truth(const json& truth, const std::string& pointer,
                  std::vector<std::string>& warnings) {
  require_object(truth, pointer);
  for (const auto& [key, value] : truth.items()) {
    if (!schema_truth_fields().contains(key)) {
      warnings.push_back(pointer + "/" + escape_pointer_token(key) +
                         ": not a truth field of eval/manifest.schema.json (" +
                         join({schema_truth_fields().begin(), schema_truth_fields().end()}) +
                         "); not used");
    }
  }
  Truth parsed;
  parsed.steps = optional_count(truth, "steps", pointer);
  parsed.distance_m = optional_number(truth, "distance_m", pointer, true);
  parsed.mean_step_length_m = optional_number(truth, "mean_step_length_m", pointer, true);
  parsed.start_to_end_m = optional_number(truth, "start_to_end_m", pointer, false);
  parsed.duration_s = optional_number(truth, "duration_s", pointer, true);
  parsed.walk_start_s = optional_number(truth, "walk_start_s", pointer, false);
  parsed.walk_end_s = optional_number(truth, "walk_end_s", pointer, false);
  if (parsed.walk_start_s && parsed.walk_end_s && *parsed.walk_end_s <= *parsed.walk_start_s) {
    throw formats::FieldError(pointer + "/walk_end_s", "expected a time after walk_start_s");
  }
  for (const char* key : {"waypoints", "landmarks"}) {
    if (const std::optional<std::uint64_t> count = optional_count(truth, key, pointer)) {
      parsed.reference_points = count;
    }
  }
  parsed.reference_positions = parse_reference_positions(truth, pointer);
  return parsed;
}

ManifestRecording parse_recording(const json& entry, const std::string& pointer,
                                  const std::filesystem::path& base_dir,
                                  std::vector<std::string>& warnings) {
  require_object(entry, pointer);
  ManifestRecording recording;
  recording.pointer = pointer;
  recording.id = require_string(entry, "id", pointer);
  recording.set = recording.id.substr(0, recording.id.find('/'));
  const std::string format = require_string(entry, "format", pointer);
  const std::optional<formats::Format> parsed = formats::parse_format(format);
  if (!parsed) {
    throw formats::FieldError(
        pointer + "/format",
        "unknown format '" + format + "'; expected csv, ilc, ipin, sensorlogger or phyphox");
  }
  recording.request.format = *parsed;
  const auto files = entry.find("files");
  if (files == entry.end())
    throw formats::FieldError(pointer + "/files", "required; expected an object");
  parse_files(*files, pointer + "/files", base_dir, recording.request);
  if (const auto options = entry.find("options"); options != entry.end()) {
    parse_options(*options, pointer + "/options", recording.request);
  }
  recording.placement = optional_string(entry, "placement", pointer).value_or("unspecified");
  if (recording.placement.empty()) recording.placement = "unspecified";
  recording.device = optional_string(entry, "device", pointer).value_or("");
  if (const auto truth = entry.find("truth"); truth != entry.end()) {
    recording.truth = parse_truth(*truth, pointer + "/truth", warnings);
  }
  return recording;
}

// 1-based line of a byte offset in text.
std::size_t line_of(const std::string& text, std::size_t offset) {
  const auto end = text.begin() + static_cast<std::ptrdiff_t>(std::min(offset, text.size()));
  return 1 + static_cast<std::size_t>(std::count(text.begin(), end, '\n'));
}

}  // namespace

Manifest parse_manifest(const json& document, const std::filesystem::path& base_dir) {
  require_object(document, "");
  const auto version = document.find("version");
  if (version == document.end() || !version->is_number_integer() || version->get<int>() != 1) {
    throw formats::FieldError("/version", "expected 1 (the manifest schema version)");
  }
  const auto recordings = document.find("recordings");
  if (recordings == document.end() || !recordings->is_array()) {
    throw formats::FieldError("/recordings", "required; expected an array of recordings");
  }
  Manifest manifest;
  std::map<std::string, std::string> seen;  // id -> pointer
  for (std::size_t i = 0; i < recordings->size(); ++i) {
    const std::string pointer = "/recordings/" + std::to_string(i);
    ManifestRecording recording =
        parse_recording((*recordings)[i], pointer, base_dir, manifest.warnings);
    if (const auto [it, inserted] = seen.emplace(recording.id, pointer); !inserted) {
      throw formats::FieldError(pointer + "/id",
                                "'" + recording.id + "' is already the id of " + it->second);
    }
    manifest.recordings.push_back(std::move(recording));
  }
  return manifest;
}

Manifest read_manifest(const std::string& path) {
  std::ifstream in = formats::open_input_file(path);
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  json document;
  try {
    document = json::parse(text);
  } catch (const json::parse_error& error) {
    throw formats::ImportError(path, line_of(text, error.byte),
                               std::string("not JSON: ") + error.what());
  }
  try {
    return parse_manifest(document, std::filesystem::path(path).parent_path());
  } catch (const formats::FieldError& error) {
    throw formats::ImportError(path, 0, error.pointer() + ": " + error.reason());
  }
}

}  // namespace pedonav::eval

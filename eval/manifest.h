#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "formats/importers.h"
#include "formats/recording.h"

namespace pedonav::eval {

// Ground truth of one recording, as far as the manifest gives it (../shared/data/README.md).
// walk_start_s/walk_end_s are seconds on the recording's own clock (ipin: app time, like POSI).
struct Truth {
  std::optional<std::uint64_t> steps;
  std::optional<double> distance_m;
  std::optional<double> mean_step_length_m;
  std::optional<double> start_to_end_m;
  std::optional<double> duration_s;
  std::optional<double> walk_start_s;
  std::optional<double> walk_end_s;
  std::optional<std::uint64_t> reference_points;  // `waypoints` or `landmarks`: expected count
  // `reference_positions` given as a list of {t_s, x_m, y_m} (csv recordings: t_s on the csv
  // clock, x, y metres in a right-handed horizontal frame), in time order; empty when the truth
  // has none or describes them in words (ilc, ipin: the file holds them).
  std::vector<formats::ReferencePosition> reference_positions;
};

struct ManifestRecording {
  std::string id;                  // "oxford/user1_hand"
  std::string set;                 // the id before its first '/': "oxford"
  std::string pointer;             // where it is in the manifest: "/recordings/4"
  formats::ImportRequest request;  // paths resolved against the manifest's folder
  std::string placement;           // as written; "unspecified" when absent
  std::string device;
  Truth truth;
};

struct Manifest {
  std::vector<ManifestRecording> recordings;
  // What was read but not used, for the user: "/recordings/3/truth/step_count: not a truth field
  // of eval/manifest.schema.json (...); not used".
  std::vector<std::string> warnings;
};

// eval/manifest.schema.json (JSON Schema 2020-12), embedded at build time: the manifest's schema,
// whose truth fields are the ones parse_manifest knows.
const std::string& manifest_schema();

// Validates a manifest document (version 1) and resolves its relative paths against base_dir.
// Recordings need a unique `id`, a known `format` and the `files` that format reads (csv:
// accelerometer [gyroscope]; ilc, ipin: log; sensorlogger: dir; phyphox: dir or file); `options`
// (csv only) are columns, gyroscope_columns, time_unit (s, ms, us, ns) and skip_lines; known
// `truth` fields must have their types (reference_positions: a list of {t_s, x_m, y_m} in time
// order, or free text that describes where the file holds them); a truth field the schema does not
// list is a warning. Other fields of an entry (licence, sensors, ...) are not read. Throws
// FieldError with the JSON pointer of the first bad value and what was expected.
Manifest parse_manifest(const nlohmann::json& document, const std::filesystem::path& base_dir);

// Reads and parses a manifest file. Throws ImportError naming the file: unreadable, not JSON
// (with the line), or a FieldError's pointer and reason.
Manifest read_manifest(const std::string& path);

}  // namespace pedonav::eval

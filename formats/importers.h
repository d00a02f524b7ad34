#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "formats/csv_importer.h"
#include "formats/recording.h"

namespace pedonav::formats {

// The recording formats pedonav reads (../shared/data/README.md describes them as they are).
enum class Format { kCsv, kIlc, kIpin, kSensorLogger, kPhyphox };

// "csv", "ilc", "ipin", "sensorlogger", "phyphox"; nullopt otherwise.
std::optional<Format> parse_format(std::string_view name);
std::string_view format_name(Format format);

// What to import. csv is the two-file format: accelerometer (and optionally gyroscope) with their
// options; the other formats read `input`: the ilc or ipin log, the sensorlogger export (folder or
// ZIP), the phyphox export (CSV file, folder or ZIP).
struct ImportRequest {
  Format format = Format::kCsv;
  std::string input;
  std::string accelerometer;
  std::string gyroscope;
  CsvOptions accelerometer_options;
  CsvOptions gyroscope_options;
  // csv: the accelerometer file holds linear acceleration (gravity removed); gravity is put back
  // along the steps' bounce (formats/linear_acceleration.h) and the notes say so.
  bool linear_acceleration = false;
};

// Reads the request's files into a Recording, or throws ImportError naming the file (and line).
// For csv the report notes what the CSV importer repaired (spread bursts, rows logged twice, a
// file written twice) and drops leading all-zero accelerometer samples, which are placeholders
// (Oxford's validation files start with one), not readings.
Recording import_recording(const ImportRequest& request);

// The format of a file or folder, from its content, when it is unambiguous: an ilc path file
// (`unix_ms<TAB>TYPE_...` records), an ipin log (`ACCE;`, `GYRO;`, `POSI;` records), a phyphox
// CSV (quoted "Time (s)" header), a folder or ZIP with a Sensor Logger Accelerometer.csv (header
// starting `time`) or with phyphox CSVs, else a numeric CSV file. Throws ImportError saying what
// was found when it cannot tell.
Format detect_format(const std::string& path);

}  // namespace pedonav::formats

#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "formats/csv_importer.h"
#include "formats/recording.h"
#include "formats/source.h"

namespace pedonav::formats {

// The recording formats pedonav reads (../shared/data/README.md describes them as they are).
enum class Format { kCsv, kIlc, kIpin, kSensorLogger, kPhyphox };

// "csv", "ilc", "ipin", "sensorlogger", "phyphox"; nullopt otherwise.
std::optional<Format> parse_format(std::string_view name);
std::string_view format_name(Format format);

// What to import, as bytes: an upload's parts in the service, the files the path-based
// import_recording below read on the command line. csv is the two-file format: accelerometer (and
// optionally gyroscope) with their options; the other formats read `input`: the ilc or ipin log,
// the Sensor Logger export (ZIP), the phyphox export (CSV or ZIP).
struct SourceRequest {
  Format format = Format::kCsv;
  Source input;
  Source accelerometer;
  std::optional<Source> gyroscope;
  CsvOptions accelerometer_options;
  CsvOptions gyroscope_options;
  // csv: the accelerometer file holds linear acceleration (gravity removed); gravity is put back
  // along the steps' bounce (formats/linear_acceleration.h) and the notes say so.
  bool linear_acceleration = false;
};

// Reads the request's sources into a Recording, or throws ImportError naming the source (its
// name, and line). For csv the report notes what the CSV importer repaired (spread bursts, rows
// logged twice, a file written twice) and drops leading all-zero accelerometer samples, which are
// placeholders (Oxford's validation files start with one), not readings.
Recording import_recording(const SourceRequest& request);

// The format of a file's bytes, from its content, when it is unambiguous: an ilc path file
// (`unix_ms<TAB>TYPE_...` records), an ipin log (`ACCE;`, `GYRO;`, `POSI;` records), a phyphox
// CSV (quoted "Time (s)" header), a ZIP with a Sensor Logger Accelerometer.csv (header starting
// `time`) or with phyphox CSVs, else a numeric CSV file. Throws ImportError saying what was found
// when it cannot tell.
Format detect_format(const Source& source);

// The same from paths, for the command line and eval manifests: each file is read whole
// (read_input_file) and given to the byte-level import under its path, so errors say
// "PATH:LINE: ...". A folder is an export: Sensor Logger's or phyphox's CSVs (ExportFiles), or
// pedonav's own accelerometer.csv and gyroscope.csv (as `pedonav simulate` writes them) given as
// `accelerometer`.
struct ImportRequest {
  Format format = Format::kCsv;
  std::string input;
  std::string accelerometer;
  std::string gyroscope;
  CsvOptions accelerometer_options;
  CsvOptions gyroscope_options;
  bool linear_acceleration = false;  // as in SourceRequest
};

Recording import_recording(const ImportRequest& request);
// detect_format of the file, or of the folder's export (also pedonav's own CSV folder: csv).
Format detect_format(const std::string& path);

}  // namespace pedonav::formats

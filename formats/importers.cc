#include "formats/importers.h"

#include <algorithm>
#include <array>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "formats/export_files.h"
#include "formats/ilc_importer.h"
#include "formats/import_error.h"
#include "formats/ipin_importer.h"
#include "formats/line_reader.h"
#include "formats/linear_acceleration.h"
#include "formats/phyphox_importer.h"
#include "formats/sensorlogger_importer.h"
#include "formats/text_fields.h"
#include "formats/zip_reader.h"

namespace pedonav::formats {
namespace {

constexpr std::array<std::pair<Format, std::string_view>, 5> kFormats = {{
    {Format::kCsv, "csv"},
    {Format::kIlc, "ilc"},
    {Format::kIpin, "ipin"},
    {Format::kSensorLogger, "sensorlogger"},
    {Format::kPhyphox, "phyphox"},
}};

// Lines looked at to recognise a file's format.
constexpr std::size_t kDetectionLines = 64;

std::string csv_notes(const std::string& file, const CsvReport& report) {
  std::string note;
  const auto add = [&note](const std::string& part) {
    if (!note.empty()) note += "; ";
    note += part;
  };
  if (report.spread_samples > 0) {
    add(std::to_string(report.spread_samples) +
        " readings that shared a timestamp spread before it (the logger stamps bursts)");
  }
  if (report.duplicate_timestamps > 0) {
    add(std::to_string(report.duplicate_timestamps) + " rows logged twice dropped");
  }
  if (report.repeated_from_line > 0) {
    add("the file repeats its first samples verbatim from line " +
        std::to_string(report.repeated_from_line) + " (" + std::to_string(report.repeated_lines) +
        " lines, written twice): the copy was dropped");
  }
  return note.empty() ? "" : file + ": " + note;
}

std::string csv_units(const std::string& values, const CsvReport& report) {
  return "as given: " + values + "; time in " + std::string(time_unit_name(report.time_unit)) +
         (report.time_unit_detected ? " (detected)" : "");
}

// A folder of pedonav's own CSV files (accelerometer.csv, gyroscope.csv, as `pedonav simulate`
// writes) stands for the two files.
ImportRequest with_csv_folder(ImportRequest request) {
  std::error_code error;
  if (!std::filesystem::is_directory(request.accelerometer, error)) return request;
  const std::filesystem::path folder = request.accelerometer;
  request.accelerometer = (folder / "accelerometer.csv").string();
  if (request.gyroscope.empty() && std::filesystem::exists(folder / "gyroscope.csv", error)) {
    request.gyroscope = (folder / "gyroscope.csv").string();
  }
  return request;
}

Recording import_csv(const SourceRequest& request) {
  const std::string& accel_name = request.accelerometer.name;
  CsvStream accel =
      read_csv(request.accelerometer, core::Sensor::kAccelerometer, request.accelerometer_options);
  std::vector<std::string> notes;
  std::size_t zeros = 0;
  while (zeros < accel.samples.size() && accel.samples[zeros].value.isZero(0.0)) ++zeros;
  if (zeros == accel.samples.size()) {
    throw ImportError(accel_name, 0,
                      "every accelerometer sample is (0, 0, 0); expected m/s² with gravity");
  }
  if (zeros > 0) {
    accel.samples.erase(accel.samples.begin(),
                        accel.samples.begin() + static_cast<std::ptrdiff_t>(zeros));
    notes.push_back(accel_name + ": " + std::to_string(zeros) +
                    " leading all-zero sample(s) dropped (placeholders, not readings)");
  }
  if (std::string note = csv_notes(accel_name, accel.report); !note.empty()) {
    notes.push_back(std::move(note));
  }
  std::string units = "m/s² with gravity, Android signs";
  if (request.linear_acceleration) {  // after the placeholders went: they are not readings
    accel.samples = restore_gravity(accel.samples);
    units = kRestoredGravityUnits;
    notes.push_back(accel_name +
                    ": linear acceleration (--linear-acceleration): gravity put back along the "
                    "axis of the steps' bounce, for steps and step lengths; the heading's tilt is "
                    "a guess");
  }
  std::vector<SourcedStream> streams;
  streams.push_back({std::move(accel.samples), accel_name, csv_units(units, accel.report)});
  if (request.gyroscope) {
    const std::string& gyro_name = request.gyroscope->name;
    CsvStream gyro =
        read_csv(*request.gyroscope, core::Sensor::kGyroscope, request.gyroscope_options);
    if (std::string note = csv_notes(gyro_name, gyro.report); !note.empty()) {
      notes.push_back(std::move(note));
    }
    streams.push_back({std::move(gyro.samples), gyro_name, csv_units("rad/s", gyro.report)});
  }
  return assemble_recording("csv", std::move(streams), {}, std::move(notes));
}

// The first lines of a file, for recognising it.
std::vector<std::string> head_lines(const Source& source) {
  LineReader reader(source.bytes, source.name);
  std::vector<std::string> lines;
  std::string_view line;
  while (lines.size() < kDetectionLines && reader.next(line)) {
    line = trim(line);
    if (!line.empty()) lines.emplace_back(line);
  }
  return lines;
}

bool is_ilc_record(std::string_view line) {
  const std::size_t tab = line.find('\t');
  if (tab == std::string_view::npos || tab == 0) return false;
  std::int64_t t_ms = 0;
  return parse_int64(line.substr(0, tab), t_ms) == NumberStatus::kOk &&
         line.substr(tab + 1).starts_with("TYPE_");
}

bool is_ipin_record(std::string_view line) {
  for (const std::string_view tag : {"ACCE;", "GYRO;", "MAGN;", "POSI;", "AHRS;"}) {
    if (line.starts_with(tag)) return true;
  }
  return false;
}

bool is_phyphox_header(std::string_view line) { return phyphox_delimiter(line).has_value(); }

Format detect_export(const ExportFiles& files) {
  const std::optional<std::string> accel = files.find("Accelerometer.csv");
  bool sensorlogger = false;
  bool phyphox = false;
  for (const std::string& file : files.files()) {
    if (file.size() < 4 || !iequals(file.substr(file.size() - 4), ".csv")) continue;
    const std::string content = files.read(file);
    const std::string_view first = trim(std::string_view(content).substr(0, content.find('\n')));
    if (is_phyphox_header(first)) phyphox = true;
    if (accel && file == *accel && iequals(first.substr(0, 5), "time,")) sensorlogger = true;
  }
  if (sensorlogger && !phyphox) return Format::kSensorLogger;
  if (phyphox && !sensorlogger) return Format::kPhyphox;
  std::error_code error;
  if (!sensorlogger && files.is_folder() &&
      std::filesystem::exists(std::filesystem::path(files.name()) / "accelerometer.csv", error)) {
    return Format::kCsv;  // pedonav's own folder: accelerometer.csv (+ gyroscope.csv)
  }
  throw ImportError(files.name(), 0,
                    sensorlogger ? "holds both Sensor Logger and phyphox files; pass the format"
                                 : "neither a Sensor Logger export (Accelerometer.csv with a "
                                   "'time,...' header), a phyphox export (CSV files with a "
                                   "quoted \"Time (s)\" header) nor a folder of accelerometer.csv "
                                   "and gyroscope.csv; pass the format");
}

}  // namespace

std::optional<Format> parse_format(std::string_view name) {
  for (const auto& [format, format_text] : kFormats) {
    if (name == format_text) return format;
  }
  return std::nullopt;
}

std::string_view format_name(Format format) {
  for (const auto& [candidate, name] : kFormats) {
    if (candidate == format) return name;
  }
  return "unknown";
}

Recording import_recording(const SourceRequest& request) {
  switch (request.format) {
    case Format::kCsv:
      return import_csv(request);
    case Format::kIlc:
      return read_ilc(request.input);
    case Format::kIpin:
      return read_ipin(request.input);
    case Format::kSensorLogger:
      return read_sensorlogger(ExportFiles(request.input));
    case Format::kPhyphox:
      return read_phyphox(request.input);
  }
  throw ImportError(request.input.name, 0, "unknown format");
}

Format detect_format(const Source& source) {
  if (looks_like_zip(source.bytes)) return detect_export(ExportFiles(source));
  const std::vector<std::string> lines = head_lines(source);
  if (lines.empty()) throw ImportError(source.name, 0, "empty file; cannot detect its format");
  for (const std::string& line : lines) {
    if (is_ilc_record(line)) return Format::kIlc;
    if (is_ipin_record(line)) return Format::kIpin;
  }
  if (is_phyphox_header(lines.front())) return Format::kPhyphox;
  std::vector<std::string_view> fields;
  for (const std::string& line : lines) {
    if (line.front() == '#' || line.front() == '%') continue;
    for (const char delimiter : {',', ';', '\t', ' '}) {
      split(line, delimiter, fields);
      double value = 0.0;
      if (fields.size() >= 4 && std::all_of(fields.begin(), fields.end(), [&](std::string_view f) {
            return parse_double(f, value) == NumberStatus::kOk;
          })) {
        return Format::kCsv;
      }
    }
  }
  throw ImportError(source.name, 0,
                    "cannot detect the format: not an ilc, ipin or phyphox file, and no line of "
                    "four or more numbers as in a CSV sample file; pass the format");
}

Recording import_recording(const ImportRequest& paths) {
  SourceRequest sources;
  sources.format = paths.format;
  sources.accelerometer_options = paths.accelerometer_options;
  sources.gyroscope_options = paths.gyroscope_options;
  sources.linear_acceleration = paths.linear_acceleration;
  if (paths.format == Format::kCsv) {
    const ImportRequest files = with_csv_folder(paths);
    const std::string accelerometer = read_input_file(files.accelerometer);
    const std::string gyroscope = files.gyroscope.empty() ? "" : read_input_file(files.gyroscope);
    sources.accelerometer = {accelerometer, files.accelerometer};
    if (!files.gyroscope.empty()) sources.gyroscope = Source{gyroscope, files.gyroscope};
    return import_recording(sources);
  }
  std::error_code error;
  if ((paths.format == Format::kSensorLogger || paths.format == Format::kPhyphox) &&
      std::filesystem::is_directory(paths.input, error)) {
    const ExportFiles folder = ExportFiles::folder(paths.input);
    return paths.format == Format::kSensorLogger ? read_sensorlogger(folder) : read_phyphox(folder);
  }
  const std::string input = read_input_file(paths.input);
  sources.input = {input, paths.input};
  return import_recording(sources);
}

Format detect_format(const std::string& path) {
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) return detect_export(ExportFiles::folder(path));
  // The first lines tell a log or a CSV; a ZIP is told by its directory, at its end.
  constexpr std::size_t kHeadBytes = std::size_t{1} << 20;
  const std::string head = read_input_head(path, kHeadBytes);
  if (!looks_like_zip(head)) return detect_format(Source{head, path});
  const std::string bytes = read_input_file(path);
  return detect_format(Source{bytes, path});
}

}  // namespace pedonav::formats

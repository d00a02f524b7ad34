#pragma once

#include <iosfwd>
#include <optional>
#include <string>

namespace pedonav::server {

// `pedonav process`: one recording through the pipeline: the two-file CSV format
// (--accelerometer, --gyroscope) or any format formats/importers.h reads (--input).
struct ProcessOptions {
  std::string accelerometer_path;
  std::string gyroscope_path;   // empty: accelerometer only, heading undefined
  std::string input;            // log file, export folder or ZIP (ilc, ipin, sensorlogger, phyphox)
  std::string format = "auto";  // auto: csv with --accelerometer, else detected from --input
  std::string columns;          // importer column mapping, both files
  std::string gyroscope_columns;         // overrides columns for the gyroscope file
  std::string time_unit;                 // s, ms, us, ns; empty = detect
  std::size_t skip_lines = 0;            // of the accelerometer file
  std::size_t gyroscope_skip_lines = 0;  // of the gyroscope file
  bool linear_acceleration = false;      // the accelerometer file has gravity removed
  std::string mode = "default";
  std::optional<double> step_length_m;
  std::optional<double> magnetic_heading_s;  // AttitudeSettings::magnetic_correction_s
  std::string calibration_path;              // JSON file (formats/calibration_json.h)
  std::string preset;                        // named calibration
  bool json = false;
  std::string trajectory_path;  // step track as CSV
};

// Prints the summary to out; problems with the input go to err with a non-zero return.
int run_process(const ProcessOptions& options, std::ostream& out, std::ostream& err);

}  // namespace pedonav::server

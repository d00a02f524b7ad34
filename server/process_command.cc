#include "server/process_command.h"

#include <fstream>
#include <numbers>
#include <ostream>
#include <sstream>

#include "core/pipeline.h"
#include "formats/calibration_json.h"
#include "formats/csv_importer.h"
#include "formats/csv_writer.h"
#include "formats/field_error.h"
#include "formats/import_error.h"
#include "formats/importers.h"
#include "formats/recording_json.h"
#include "formats/summary_json.h"
#include "formats/text_fields.h"

namespace pedonav::server {
namespace {

double to_deg(double rad) { return rad * 180.0 / std::numbers::pi; }

core::Calibration load_calibration(const ProcessOptions& options) {
  if (!options.preset.empty()) return *formats::calibration_preset(options.preset);
  if (options.calibration_path.empty()) return {};
  std::ifstream file(options.calibration_path);
  if (!file) throw formats::ImportError(options.calibration_path, 0, "cannot open");
  try {
    return formats::calibration_from_json(nlohmann::json::parse(file));
  } catch (const nlohmann::json::parse_error& error) {
    throw formats::ImportError(options.calibration_path, 0,
                               std::string("not JSON: ") + error.what());
  } catch (const formats::FieldError& error) {
    throw formats::ImportError(options.calibration_path, 0, error.what());
  }
}

formats::CsvOptions csv_options(const ProcessOptions& options, const std::string& columns,
                                std::size_t skip_lines) {
  formats::CsvOptions csv;
  csv.columns = columns;
  csv.skip_lines = skip_lines;
  if (!options.time_unit.empty()) csv.time_unit = formats::parse_time_unit(options.time_unit);
  return csv;
}

// The importer's request: csv from --accelerometer/--gyroscope, otherwise --input in its format.
formats::ImportRequest import_request(const ProcessOptions& options) {
  const bool csv_files = !options.accelerometer_path.empty() || !options.gyroscope_path.empty();
  if (csv_files == !options.input.empty()) {
    throw formats::ImportError(
        "pedonav process", 0,
        "give either --input PATH or --accelerometer FILE [--gyroscope FILE]");
  }
  formats::ImportRequest request;
  if (options.format != "auto") {
    request.format = *formats::parse_format(options.format);
  } else if (!csv_files) {
    request.format = formats::detect_format(options.input);
  }
  if (request.format != formats::Format::kCsv) {
    if (options.linear_acceleration) {
      throw formats::ImportError("pedonav process", 0,
                                 "--linear-acceleration is for csv files (a phyphox export says "
                                 "what it holds in its header)");
    }
    if (csv_files) {
      throw formats::ImportError(
          "pedonav process", 0,
          "--accelerometer and --gyroscope are for --format csv; give --input");
    }
    request.input = options.input;
    return request;
  }
  request.accelerometer = csv_files ? options.accelerometer_path : options.input;
  request.gyroscope = options.gyroscope_path;
  request.linear_acceleration = options.linear_acceleration;
  request.accelerometer_options = csv_options(options, options.columns, options.skip_lines);
  request.gyroscope_options = csv_options(
      options, options.gyroscope_columns.empty() ? options.columns : options.gyroscope_columns,
      options.gyroscope_skip_lines);
  return request;
}

void print_text(const core::PipelineSettings& settings, const core::PipelineSummary& summary,
                const formats::ImportReport& report, std::ostream& out) {
  const std::string step_length =
      settings.step_length_model == core::StepLengthModel::kConstant
          ? formats::format_number("%.3f", settings.step_length_m) + " m"
          : "Weinberg, K " + formats::format_number("%.3f", settings.weinberg_k);
  out << "pedonav process, mode " << core::mode_name(settings.mode) << ", step length "
      << step_length << ", format " << report.format << "\n";
  for (const std::string& note : report.notes) out << "  note: " << note << "\n";
  for (int i = 0; i < core::kSensorCount; ++i) {
    const core::StreamStats& stream = summary.streams[static_cast<std::size_t>(i)];
    if (stream.samples == 0) continue;
    out << "  " << core::sensor_name(static_cast<core::Sensor>(i)) << ": " << stream.samples
        << " samples, " << formats::format_number("%.1f", stream.mean_rate_hz()) << " Hz\n";
  }
  out << "  duration:        " << formats::format_number("%.2f", summary.duration_s) << " s\n";
  out << "  steps:           " << summary.steps << "\n";
  out << "  distance:        " << formats::format_number("%.2f", summary.distance_m) << " m\n";
  out << "  final position:  x " << formats::format_number("%.2f", summary.position_m.x())
      << " m, y " << formats::format_number("%.2f", summary.position_m.y()) << " m\n";
  if (summary.heading_available) {
    out << "  heading:         final "
        << formats::format_number("%.1f", to_deg(summary.heading_rad)) << " deg, mean over steps "
        << formats::format_number("%.1f", to_deg(summary.step_heading.mean_rad)) << " deg\n";
  } else {
    out << "  heading:         undefined (no gyroscope); the track is drawn straight ahead\n";
  }
  const core::InertialNavigator::State& ins = summary.ins;
  out << "  INS position:    x " << formats::format_number("%.3f", ins.position_m.x()) << " m, y "
      << formats::format_number("%.3f", ins.position_m.y()) << " m, z "
      << formats::format_number("%.3f", ins.position_m.z()) << " m\n";
  out << "  INS velocity:    x " << formats::format_number("%.3f", ins.velocity_mps.x())
      << " m/s, y " << formats::format_number("%.3f", ins.velocity_mps.y()) << " m/s, z "
      << formats::format_number("%.3f", ins.velocity_mps.z()) << " m/s\n";
  if (summary.late_samples > 0 || summary.gaps > 0) {
    out << "  warnings:        " << summary.late_samples << " late samples dropped, "
        << summary.gaps << " gaps not integrated\n";
  }
}

void write_trajectory(const std::string& path, const std::vector<core::Step>& steps) {
  std::ofstream file(path);
  if (file) file << formats::trajectory_csv(steps);
  if (!file || !file.flush()) throw formats::ImportError(path, 0, "cannot write");
}

}  // namespace

int run_process(const ProcessOptions& options, std::ostream& out, std::ostream& err) {
  try {
    core::PipelineSettings settings = core::settings_for(*core::parse_mode(options.mode));
    settings.calibration = load_calibration(options);
    if (options.step_length_m) core::set_constant_step_length(settings, *options.step_length_m);
    if (options.magnetic_heading_s) {
      settings.attitude.magnetic_correction_s = *options.magnetic_heading_s;
    }

    const formats::Recording recording = formats::import_recording(import_request(options));
    settings.merge.expected_sensors = 1u << static_cast<unsigned>(core::Sensor::kAccelerometer);
    if (recording.has(core::Sensor::kGyroscope)) {
      settings.merge.expected_sensors |= 1u << static_cast<unsigned>(core::Sensor::kGyroscope);
    }

    if (options.magnetic_heading_s && !recording.has(core::Sensor::kMagnetometer)) {
      err << "pedonav: note: --magnetic-heading: the recording has no magnetometer; the heading "
             "is the gyroscope's alone\n";
    }
    core::Pipeline pipeline(settings);
    pipeline.add(recording.samples);
    pipeline.finish();
    const core::PipelineSummary summary = pipeline.summary();

    if (!options.trajectory_path.empty())
      write_trajectory(options.trajectory_path, pipeline.steps());
    if (options.json) {
      nlohmann::json json = formats::summary_to_json(summary);
      json["mode"] = core::mode_name(settings.mode);
      json["step_length_model"] = core::step_length_model_name(settings.step_length_model);
      if (settings.step_length_model == core::StepLengthModel::kConstant) {
        json["step_length_m"] = settings.step_length_m;
      } else {
        json["weinberg_k"] = settings.weinberg_k;
      }
      json["import"] = formats::import_report_to_json(recording.report);
      out << json.dump() << "\n";
    } else {
      print_text(settings, summary, recording.report, out);
    }
    return 0;
  } catch (const formats::ImportError& error) {
    err << "pedonav: error: " << error.what() << "\n";
    return 1;
  }
}

}  // namespace pedonav::server

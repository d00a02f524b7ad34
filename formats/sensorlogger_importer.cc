#include "formats/sensorlogger_importer.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <sstream>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

#include "core/ins.h"
#include "formats/export_files.h"
#include "formats/import_error.h"
#include "formats/line_reader.h"
#include "formats/sample_stream.h"
#include "formats/sensorlogger_conventions.h"
#include "formats/text_fields.h"

namespace pedonav::formats {
namespace {

using core::kStandardGravityMps2;
constexpr double kStillWindowS = 1.0;
constexpr std::size_t kMinStillSamples = 10;

// One row of a Sensor Logger CSV: the time and the requested columns, in the order requested.
struct TableRow {
  std::int64_t t_ns = 0;
  std::array<double, 4> values{};
  std::size_t line = 0;
};

struct Table {
  std::string name;  // for messages
  std::vector<TableRow> rows;
};

// Reads `time` and the named columns (at most four) of one CSV file of the export.
Table read_table(const ExportFiles& files, const std::string& file,
                 const std::vector<std::string_view>& columns) {
  Table table;
  table.name = files.display_name(file);
  const std::string content = files.read(file);
  LineReader reader(content, table.name);
  std::string_view line;
  std::vector<std::string_view> fields;
  std::vector<std::size_t> index;  // time first, then the columns
  std::size_t min_fields = 0;
  while (reader.next(line)) {
    line = trim(line);
    if (line.empty()) continue;
    split(line, ',', fields);
    const std::size_t number = reader.line_number();
    if (index.empty()) {
      std::vector<std::string_view> wanted = {"time"};
      wanted.insert(wanted.end(), columns.begin(), columns.end());
      for (const std::string_view name : wanted) {
        const auto found = std::find_if(fields.begin(), fields.end(), [name](std::string_view f) {
          return iequals(trim(f), name);
        });
        if (found == fields.end()) {
          std::string expected;
          for (const std::string_view column : wanted) {
            if (!expected.empty()) expected += ',';
            expected += column;
          }
          throw ImportError(table.name, number,
                            "header " + quote_field(line) + " has no column '" + std::string(name) +
                                "'; expected the columns " + expected + " in any order");
        }
        index.push_back(static_cast<std::size_t>(found - fields.begin()));
        min_fields = std::max(min_fields, index.back() + 1);
      }
      continue;
    }
    if (fields.size() < min_fields) {
      throw ImportError(table.name, number,
                        "found " + std::to_string(fields.size()) + " fields; expected " +
                            std::to_string(min_fields) + " as in the header");
    }
    TableRow row;
    row.line = number;
    NumberStatus status = parse_int64(fields[index[0]], row.t_ns);
    if (status != NumberStatus::kOk) {
      throw ImportError(table.name, number,
                        "time " + quote_field(fields[index[0]]) + " " +
                            std::string(describe(status)) + "; expected epoch nanoseconds");
    }
    for (std::size_t i = 1; i < index.size(); ++i) {
      status = parse_double(fields[index[i]], row.values[i - 1]);
      if (status != NumberStatus::kOk) {
        throw ImportError(table.name, number,
                          "column '" + std::string(columns[i - 1]) + "' (" +
                              quote_field(fields[index[i]]) + ") " + std::string(describe(status)));
      }
    }
    if (!table.rows.empty() && row.t_ns < table.rows.back().t_ns) {
      throw ImportError(
          table.name, number,
          "time " + std::string(fields[index[0]]) + " is earlier than the time on line " +
              std::to_string(table.rows.back().line) + "; expected rows in time order");
    }
    table.rows.push_back(row);
  }
  if (index.empty()) throw ImportError(table.name, 0, "empty file; expected a header and rows");
  return table;
}

std::optional<Table> read_optional(const ExportFiles& files, std::string_view name,
                                   const std::vector<std::string_view>& columns) {
  const std::optional<std::string> file = files.find(name);
  if (!file) return std::nullopt;
  return read_table(files, *file, columns);
}

Eigen::Vector3d xyz(const TableRow& row) { return {row.values[0], row.values[1], row.values[2]}; }

// The mean vector over the one-second window where |value| varies least (the phone at rest).
struct StillWindow {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  double mean_norm = 0.0;
  double start_s = 0.0;  // from the first row
};

StillWindow stillest_window(const std::vector<TableRow>& rows) {
  const std::int64_t window_ns = static_cast<std::int64_t>(kStillWindowS * core::kNsPerS);
  std::vector<double> sum(rows.size() + 1, 0.0);
  std::vector<double> sum_sq(rows.size() + 1, 0.0);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const double norm = xyz(rows[i]).norm();
    sum[i + 1] = sum[i] + norm;
    sum_sq[i + 1] = sum_sq[i] + norm * norm;
  }
  std::size_t best_begin = 0;
  std::size_t best_end = rows.size();
  double best_variance = -1.0;
  std::size_t end = 0;
  for (std::size_t begin = 0; begin < rows.size(); ++begin) {
    while (end < rows.size() &&
           core::saturating_sub(rows[end].t_ns, rows[begin].t_ns) < window_ns) {
      ++end;
    }
    const std::size_t count = end - begin;
    if (count < kMinStillSamples) continue;
    const double n = static_cast<double>(count);
    const double mean = (sum[end] - sum[begin]) / n;
    const double variance = (sum_sq[end] - sum_sq[begin]) / n - mean * mean;
    if (best_variance < 0.0 || variance < best_variance) {
      best_variance = variance;
      best_begin = begin;
      best_end = end;
    }
    if (end == rows.size()) break;
  }
  StillWindow still;
  for (std::size_t i = best_begin; i < best_end; ++i) {
    still.mean += xyz(rows[i]);
    still.mean_norm += xyz(rows[i]).norm();
  }
  const auto n = static_cast<double>(std::max<std::size_t>(best_end - best_begin, 1));
  still.mean /= n;
  still.mean_norm /= n;
  still.start_s =
      rows.empty() ? 0.0
                   : core::ns_to_s(core::saturating_sub(rows[best_begin].t_ns, rows.front().t_ns));
  return still;
}

double median_norm(const std::vector<TableRow>& rows) {
  std::vector<double> norms;
  norms.reserve(rows.size());
  for (const TableRow& row : rows) norms.push_back(xyz(row).norm());
  const auto middle = norms.begin() + static_cast<std::ptrdiff_t>(norms.size() / 2);
  std::nth_element(norms.begin(), middle, norms.end());
  return *middle;
}

// Gravity at time t_ns, linear between the rows around it (rows non-empty, in time order).
Eigen::Vector3d interpolate(const std::vector<TableRow>& rows, std::size_t& cursor,
                            std::int64_t t_ns) {
  while (cursor + 1 < rows.size() && rows[cursor + 1].t_ns <= t_ns) ++cursor;
  if (cursor + 1 >= rows.size() || t_ns <= rows[cursor].t_ns) return xyz(rows[cursor]);
  const TableRow& a = rows[cursor];
  const TableRow& b = rows[cursor + 1];
  const double f = static_cast<double>(core::saturating_sub(t_ns, a.t_ns)) /
                   static_cast<double>(core::saturating_sub(b.t_ns, a.t_ns));
  return xyz(a) + f * (xyz(b) - xyz(a));
}

Eigen::Vector3d up_in_body(const TableRow& orientation) {
  return formats::up_in_body(orientation.values[3], orientation.values[0], orientation.values[1],
                             orientation.values[2]);
}

std::string metadata_value(const ExportFiles& files, std::string_view column) {
  const std::optional<std::string> file = files.find("Metadata.csv");
  if (!file) return {};
  std::istringstream in(files.read(*file));
  std::string header;
  std::string values;
  std::getline(in, header);
  std::getline(in, values);
  std::vector<std::string_view> names;
  std::vector<std::string_view> fields;
  split(trim(header), ',', names);
  split(trim(values), ',', fields);
  for (std::size_t i = 0; i < names.size() && i < fields.size(); ++i) {
    if (iequals(names[i], column)) return std::string(fields[i]);
  }
  return {};
}

class SensorLoggerImport {
 public:
  explicit SensorLoggerImport(const ExportFiles& files) : files_(files) {}

  Recording run() {
    const std::string platform = metadata_value(files_, "platform");
    const std::string device = metadata_value(files_, "device name");
    if (!device.empty() || !platform.empty()) {
      notes_.push_back("device: " + device + (platform.empty() ? "" : " (" + platform + ")"));
    }
    std::vector<SourcedStream> streams;
    streams.push_back(acceleration(platform));
    for (const auto& [name, sensor, units] :
         {std::tuple{"Gyroscope.csv", core::Sensor::kGyroscope, "rad/s"},
          std::tuple{"Magnetometer.csv", core::Sensor::kMagnetometer, "µT"}}) {
      const std::optional<Table> table = read_optional(files_, name, {"x", "y", "z"});
      if (!table) continue;
      streams.push_back({to_samples(*table, sensor, 1.0), table->name, units});
    }
    return assemble_recording("sensorlogger", std::move(streams), {}, std::move(notes_));
  }

 private:
  static std::vector<core::Sample> to_samples(const Table& table, core::Sensor sensor,
                                              double scale) {
    std::vector<TimedRow> rows;
    rows.reserve(table.rows.size());
    for (const TableRow& row : table.rows) rows.push_back({row.t_ns, scale * xyz(row), row.line});
    return finish_stream(rows, sensor).samples;
  }

  SourcedStream acceleration(const std::string& platform) {
    std::optional<Table> total = read_optional(files_, "TotalAcceleration.csv", {"x", "y", "z"});
    std::string units;
    double scale = 1.0;
    if (total) {
      notes_.push_back("acceleration with gravity from " + total->name);
      require_rows(*total);
      scale = units_from_still(*total, units);
    } else {
      const std::optional<std::string> file = files_.find("Accelerometer.csv");
      if (!file) {
        throw ImportError(files_.display_name("Accelerometer.csv"), 0,
                          "not found; expected a Sensor Logger export with Accelerometer.csv (or "
                          "TotalAcceleration.csv)");
      }
      total = read_table(files_, *file, {"x", "y", "z"});
      require_rows(*total);
      const std::optional<Table> gravity = read_optional(files_, "Gravity.csv", {"x", "y", "z"});
      scale = gravity ? add_gravity(*total, *gravity, units) : units_from_still(*total, units);
    }
    const double sign = sign_convention(*total, platform);
    if (sign < 0.0) units += ", signs negated (iOS convention)";
    return {to_samples(*total, core::Sensor::kAccelerometer, sign * scale), total->name,
            "m/s² with gravity" + units};
  }

  static void require_rows(const Table& table) {
    if (table.rows.empty()) throw ImportError(table.name, 0, "no rows after the header");
  }

  // The scale to m/s² of a total acceleration, from its stillest second.
  double units_from_still(const Table& total, std::string& units) {
    const StillWindow still = stillest_window(total.rows);
    const std::optional<double> scale = sensorlogger_unit_scale(still.mean_norm);
    if (!scale) {
      throw ImportError(
          total.name, 0,
          "cannot tell the units: the stillest second (from " +
              format_number("%.1f", still.start_s) + " s) has a mean |acceleration| " + "of " +
              format_number("%.3g", still.mean_norm) +
              ", neither ~1 (g) nor ~9.8 (m/s²); gravity removed and no Gravity.csv?");
    }
    units = *scale == 1.0 ? ", in m/s²" : ", converted from g";
    notes_.push_back("units: " + std::string(*scale == 1.0 ? "m/s²" : "g") + " (|acceleration| " +
                     format_number("%.3g", still.mean_norm) + " over the stillest second, from " +
                     format_number("%.1f", still.start_s) + " s)");
    return *scale;
  }

  // Adds Gravity.csv to the accelerometer (unless it already holds gravity); returns the scale.
  double add_gravity(Table& accel, const Table& gravity, std::string& units) {
    require_rows(gravity);
    const double gravity_norm = median_norm(gravity.rows);
    const std::optional<double> scale = sensorlogger_unit_scale(gravity_norm);
    if (!scale) {
      throw ImportError(gravity.name, 0,
                        "median |gravity| is " + format_number("%.3g", gravity_norm) +
                            ", neither ~1 (g) nor ~9.8 (m/s²); expected the gravity vector");
    }
    const std::string unit_name = *scale == 1.0 ? "m/s²" : "g";
    units = *scale == 1.0 ? ", in m/s²" : ", converted from g";
    const StillWindow still = stillest_window(accel.rows);
    if (still.mean_norm > 0.5 * gravity_norm) {
      notes_.push_back("Accelerometer.csv already holds gravity (|a| " +
                       format_number("%.3g", still.mean_norm) +
                       " at rest): Gravity.csv not added; units " + unit_name);
      return *scale;
    }
    std::size_t cursor = 0;
    std::size_t interpolated = 0;
    for (TableRow& row : accel.rows) {
      const Eigen::Vector3d total = xyz(row) + interpolate(gravity.rows, cursor, row.t_ns);
      if (gravity.rows[cursor].t_ns != row.t_ns) ++interpolated;
      row.values = {total.x(), total.y(), total.z(), 0.0};
    }
    notes_.push_back("gravity added back from " + gravity.name + " (units " + unit_name +
                     ", median |gravity| " + format_number("%.4g", gravity_norm) + ")" +
                     (interpolated > 0
                          ? "; interpolated at " + std::to_string(interpolated) + " timestamps"
                          : ""));
    return *scale;
  }

  // +1 when the acceleration follows Android's sign (along +up at rest), −1 for iOS's.
  double sign_convention(const Table& total, const std::string& platform) {
    if (const std::optional<Table> orientation =
            read_optional(files_, "Orientation.csv", {"qx", "qy", "qz", "qw"});
        orientation && !orientation->rows.empty()) {
      std::size_t cursor = 0;
      double sum_cos = 0.0;
      for (const TableRow& row : total.rows) {
        while (cursor + 1 < orientation->rows.size() &&
               orientation->rows[cursor + 1].t_ns <= row.t_ns) {
          ++cursor;
        }
        const double norm = xyz(row).norm();
        if (norm > 0.0) sum_cos += xyz(row).dot(up_in_body(orientation->rows[cursor])) / norm;
      }
      const double mean_cos = sum_cos / static_cast<double>(total.rows.size());
      if (std::abs(mean_cos) > 0.5) {
        const bool ios = mean_cos < 0.0;
        notes_.push_back(std::string(ios ? "iOS sign convention detected: accelerometer negated"
                                         : "Android sign convention detected") +
                         " (mean cosine " + format_number("%.2f", mean_cos) +
                         " between acceleration and up from " + orientation->name + ")");
        return ios ? -1.0 : 1.0;
      }
      notes_.push_back("Orientation.csv does not tell the sign (mean cosine " +
                       format_number("%.2f", mean_cos) + " between acceleration and up)");
    }
    const StillWindow still = stillest_window(total.rows);
    const Eigen::Vector3d mean = still.mean;
    Eigen::Index axis = 0;
    mean.cwiseAbs().maxCoeff(&axis);
    if (axis == 2 && std::abs(mean.z()) > 0.7 * mean.norm()) {
      const bool ios = mean.z() < 0.0;
      notes_.push_back(std::string(ios ? "iOS sign convention detected: accelerometer negated"
                                       : "Android sign convention detected") +
                       " (gravity on z at rest, taken as screen up)");
      return ios ? -1.0 : 1.0;
    }
    const bool ios = iequals(platform.substr(0, 3), "ios");
    notes_.push_back(
        std::string(ios ? "iOS" : "Android") + " sign convention assumed from " +
        (platform.empty() ? "no platform in Metadata.csv" : "platform '" + platform + "'") +
        (ios ? ": accelerometer negated" : "") +
        " (no Orientation.csv and no face-up rest to check it)");
    return ios ? -1.0 : 1.0;
  }

  const ExportFiles& files_;
  std::vector<std::string> notes_;
};

}  // namespace

Recording read_sensorlogger(const ExportFiles& files) { return SensorLoggerImport(files).run(); }

}  // namespace pedonav::formats

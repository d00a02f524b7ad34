#include "formats/phyphox_importer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numbers>
#include <optional>
#include <string_view>
#include <utility>
#include <vector>

#include "core/ins.h"
#include "formats/export_files.h"
#include "formats/import_error.h"
#include "formats/line_reader.h"
#include "formats/linear_acceleration.h"
#include "formats/sample_stream.h"
#include "formats/text_fields.h"
#include "formats/zip_reader.h"

namespace pedonav::formats {
namespace {

using core::kStandardGravityMps2;

// The quantity a column measures, and its factor to canonical units.
struct Quantity {
  core::Sensor sensor;
  double scale;
};

std::string lower(std::string_view text) {
  std::string out(text);
  for (char& c : out) c = to_lower(c);
  return out;
}

std::string_view unquote(std::string_view text) {
  text = trim(text);
  if (text.size() >= 2 && text.front() == '"' && text.back() == '"') {
    text = text.substr(1, text.size() - 2);
  }
  return trim(text);
}

// "Acceleration x (m/s^2)" -> name "acceleration x", unit "m/s^2".
std::pair<std::string, std::string> name_and_unit(std::string_view header) {
  const std::size_t open = header.rfind('(');
  if (open == std::string_view::npos || header.back() != ')') return {lower(trim(header)), ""};
  return {lower(trim(header.substr(0, open))),
          std::string(trim(header.substr(open + 1, header.size() - open - 2)))};
}

// Where the axis word (" x", " y" or " z", followed by a space or the end) starts in a column
// name, or npos.
std::size_t axis_position(std::string_view name) {
  for (std::size_t at = 0; at + 1 < name.size(); ++at) {
    const char letter = to_lower(name[at + 1]);
    if (name[at] == ' ' && letter >= 'x' && letter <= 'z' &&
        (at + 2 == name.size() || name[at + 2] == ' ')) {
      return at;
    }
  }
  return std::string_view::npos;
}

// 0, 1, 2 for a name with the axis word x, y, z; -1 without one.
int axis_of(std::string_view name) {
  const std::size_t at = axis_position(name);
  return at == std::string_view::npos ? -1 : to_lower(name[at + 1]) - 'x';
}

bool is_csv(std::string_view file) {
  return file.size() >= 4 && iequals(file.substr(file.size() - 4), ".csv");
}

std::optional<double> unit_factor(core::Sensor sensor, const std::string& unit) {
  const std::string u = lower(unit);
  switch (sensor) {
    case core::Sensor::kAccelerometer:
      if (u == "m/s^2" || u == "m/s²" || u == "m/s2" || u.empty()) return 1.0;
      if (u == "g") return kStandardGravityMps2;
      return std::nullopt;
    case core::Sensor::kGyroscope:
      if (u == "rad/s" || u.empty()) return 1.0;
      if (u == "deg/s" || u == "°/s") return std::numbers::pi / 180.0;
      return std::nullopt;
    case core::Sensor::kMagnetometer:
      if (u == "µt" || u == "μt" || u == "ut" || u.empty()) return 1.0;
      if (u == "nt") return 1e-3;
      if (u == "mt") return 1e3;
      return std::nullopt;
  }
  return std::nullopt;
}

// A time column and the sensor axes that follow it.
struct Group {
  std::size_t time_column = 0;
  double time_scale_ns = core::kNsPerS;  // per unit of the time column
  std::optional<core::Sensor> sensor;
  double scale = 1.0;
  std::array<std::optional<std::size_t>, 3> axes;
  std::string label;    // e.g. "Acceleration", for notes
  bool linear = false;  // "Linear Acceleration": an accelerometer without gravity
};

class PhyphoxFile {
 public:
  PhyphoxFile(std::string name, std::vector<std::string>& notes)
      : name_(std::move(name)), notes_(notes) {}

  // Adds this file's sensor streams to streams (keyed by sensor; the first file wins), linear
  // acceleration to `linear`.
  void read(std::string_view text, std::map<core::Sensor, SourcedStream>& streams,
            std::optional<SourcedStream>& linear) {
    LineReader reader(text, name_);
    std::string_view line;
    while (reader.next(line) && trim(line).empty()) {
    }
    if (trim(line).empty()) throw ImportError(name_, 0, "empty file; expected a phyphox header");
    parse_header(trim(line), reader.line_number());
    std::vector<RowCollector> collectors;
    for (const Group& group : groups_) collectors.emplace_back(name_, group.label);
    std::size_t nan_samples = 0;
    std::vector<std::string_view> cells;
    while (reader.next(line)) {
      line = trim(line);
      if (line.empty()) continue;
      split(line, delimiter_, cells);
      for (std::size_t g = 0; g < groups_.size(); ++g) {
        const Group& group = groups_[g];
        const std::optional<double> time = cell(cells, group.time_column, reader.line_number());
        if (!time) continue;  // padding: this column is shorter
        Eigen::Vector3d value;
        bool complete = true;
        for (int axis = 0; axis < 3; ++axis) {
          const std::optional<double> v =
              cell(cells, *group.axes[static_cast<std::size_t>(axis)], reader.line_number());
          complete = complete && v.has_value();
          value[axis] = v.value_or(0.0);
        }
        if (!complete) {
          ++nan_samples;
          continue;
        }
        const double t_ns = *time * group.time_scale_ns;
        if (!(std::abs(t_ns) < 9.2e18)) {
          throw ImportError(name_, reader.line_number(), "time out of range");
        }
        // A finite cell can still overflow its unit's conversion (1E308 g).
        const Eigen::Vector3d canonical = group.scale * value;
        if (!canonical.allFinite()) {
          throw ImportError(name_, reader.line_number(),
                            group.label + " out of range once converted from the header's unit");
        }
        collectors[g].add(std::llround(t_ns), canonical, reader.line_number());
      }
    }
    if (nan_samples > 0) {
      notes_.push_back(name_ + ": " + std::to_string(nan_samples) +
                       " samples with a NaN value skipped");
    }
    for (std::size_t g = 0; g < groups_.size(); ++g) {
      const Group& group = groups_[g];
      if (group.linear) {
        if (!linear) {
          linear = SourcedStream{finish_stream(collectors[g].rows(), *group.sensor).samples, name_,
                                 "m/s², linear (without g)"};
        }
        continue;
      }
      if (streams.contains(*group.sensor)) {
        notes_.push_back(name_ + ": a second " + group.label + " stream, not used");
        continue;
      }
      std::string units = group.sensor == core::Sensor::kAccelerometer ? "m/s² with gravity"
                          : group.sensor == core::Sensor::kGyroscope   ? "rad/s"
                                                                       : "µT";
      if (group.scale != 1.0) units += ", converted from the header's unit";
      streams[*group.sensor] = {finish_stream(collectors[g].rows(), *group.sensor).samples, name_,
                                units};
    }
  }

 private:
  void parse_header(std::string_view header, std::size_t number) {
    delimiter_ = phyphox_delimiter(header).value_or('\0');
    if (delimiter_ == '\0') {
      throw ImportError(name_, number,
                        "header " + quote_field(header) +
                            " is not a phyphox header; expected column names with their units, "
                            "\"Time (s)\" first, quoted or not, separated by commas, semicolons "
                            "or tabs");
    }
    std::vector<std::string_view> names;
    split(header, delimiter_, names);
    std::optional<Group> group;
    const auto close_group = [&] {
      if (group && group->sensor && group->axes[0] && group->axes[1] && group->axes[2]) {
        groups_.push_back(*group);
      }
    };
    for (std::size_t column = 0; column < names.size(); ++column) {
      const auto [name, unit] = name_and_unit(unquote(names[column]));
      if (name.starts_with("time")) {
        close_group();
        group = Group{};
        group->time_column = column;
        const std::string u = lower(unit);
        if (u == "ms") {
          group->time_scale_ns = 1e6;
        } else if (!u.empty() && u != "s") {
          throw ImportError(name_, number,
                            "time column " + quote_field(names[column]) + " has unit '" + unit +
                                "'; expected s or ms");
        }
        continue;
      }
      const int axis = axis_of(name);
      if (!group || axis < 0) continue;
      std::optional<core::Sensor> sensor;
      const bool linear = name.find("linear acceleration") != std::string::npos;
      if (group->sensor && group->linear != linear) continue;
      if (name.find("acceleration") != std::string::npos) {
        sensor = core::Sensor::kAccelerometer;
      } else if (name.find("gyroscope") != std::string::npos ||
                 name.find("angular velocity") != std::string::npos) {
        sensor = core::Sensor::kGyroscope;
      } else if (name.find("magnetic field") != std::string::npos) {
        sensor = core::Sensor::kMagnetometer;
      }
      if (!sensor || (group->sensor && group->sensor != sensor)) continue;
      const std::optional<double> factor = unit_factor(*sensor, unit);
      if (!factor) {
        throw ImportError(name_, number,
                          "column " + quote_field(names[column]) + " has unit '" + unit +
                              "', which is not one pedonav converts");
      }
      group->sensor = sensor;
      group->linear = linear;
      group->scale = *factor;
      group->axes[static_cast<std::size_t>(axis)] = column;
      const std::string_view label = unquote(names[column]);
      group->label = std::string(trim(label.substr(0, axis_position(label))));
    }
    close_group();
  }

  // The cell as a number; nullopt for NaN or an empty (padding) cell.
  std::optional<double> cell(const std::vector<std::string_view>& cells, std::size_t column,
                             std::size_t number) {
    if (column >= cells.size() || cells[column].empty()) return std::nullopt;
    std::string_view text = unquote(cells[column]);
    if (delimiter_ != ',' && text.find(',') != std::string_view::npos) {
      decimal_.assign(text);
      for (char& c : decimal_) c = c == ',' ? '.' : c;  // decimal comma
      text = decimal_;
    }
    double value = 0.0;
    const NumberStatus status = parse_double(text, value);
    if (status == NumberStatus::kNotFinite && iequals(text, "nan")) return std::nullopt;
    if (status != NumberStatus::kOk) {
      throw ImportError(name_, number,
                        "cell " + std::to_string(column + 1) + " (" + quote_field(cells[column]) +
                            ") " + std::string(describe(status)) + "; expected a number or NaN");
    }
    return value;
  }

  std::string name_;
  std::vector<std::string>& notes_;
  char delimiter_ = ',';
  std::vector<Group> groups_;
  std::string decimal_;
};

// The phone, from an export's meta/device.csv ("property","value" rows such as "deviceModel",
// "deviceBrand", "deviceManufacturer", "deviceRelease" and the app's "version"), for the notes:
// "phone: Google Pixel 5, Android 12 (phyphox 1.1.11)". Properties it lacks are left out; nullopt
// when it names no model.
std::optional<std::string> device_note(std::string_view text) {
  std::map<std::string, std::string> properties;
  std::size_t begin = 0;
  while (begin < text.size()) {
    const std::size_t end = std::min(text.find('\n', begin), text.size());
    const std::string_view line = trim(text.substr(begin, end - begin));
    begin = end + 1;
    // A property name holds no delimiter; the value is the rest ("iPhone12,1" holds a comma).
    const std::size_t split_at = line.find_first_of(",;\t");
    if (split_at == std::string_view::npos) continue;
    properties[lower(unquote(line.substr(0, split_at)))] =
        std::string(unquote(line.substr(split_at + 1)));
  }
  const auto property = [&properties](const char* name) {
    const auto found = properties.find(lower(name));
    return found == properties.end() ? std::string() : found->second;
  };
  const std::string model = property("deviceModel");
  if (model.empty()) return std::nullopt;
  std::string brand = property("deviceBrand");
  if (brand.empty()) brand = property("deviceManufacturer");
  const bool apple = iequals(brand, "apple") || model.starts_with("iPhone");
  std::string note = "phone: " + (brand.empty() || iequals(model.substr(0, brand.size()), brand)
                                      ? model
                                      : brand + " " + model);
  const std::string release = property("deviceRelease");
  note += std::string(", ") + (apple ? "iOS" : "Android") + (release.empty() ? "" : " " + release);
  if (const std::string version = property("version"); !version.empty()) {
    note += " (phyphox " + version + ")";
  }
  return note;
}

// The recording of the streams read from an export (named `name`) or one of its CSV files.
Recording phyphox_recording(std::map<core::Sensor, SourcedStream> streams,
                            std::optional<SourcedStream> linear, std::vector<std::string> notes,
                            const std::string& name) {
  if (linear && streams.contains(core::Sensor::kAccelerometer)) {
    notes.push_back(linear->source + ": linear acceleration not used: the export has it with g");
  } else if (linear) {
    linear->samples = restore_gravity(linear->samples);
    linear->units = kRestoredGravityUnits;
    notes.push_back(linear->source +
                    ": linear acceleration (without g): gravity put back along the axis of the "
                    "steps' bounce (formats/linear_acceleration.h), for steps and step lengths; " +
                    (streams.contains(core::Sensor::kGyroscope)
                         ? std::string("the heading's tilt is a guess")
                         : std::string("no gyroscope: no heading, the track is straight")));
    streams[core::Sensor::kAccelerometer] = std::move(*linear);
  } else if (!streams.contains(core::Sensor::kAccelerometer)) {
    throw ImportError(name, 0,
                      "no acceleration (columns \"Acceleration x/y/z\" or \"Linear Acceleration "
                      "x/y/z\" after a time column); expected a phyphox export of 'Acceleration "
                      "(with g)' or 'Acceleration (without g)'");
  }
  std::vector<SourcedStream> list;
  for (auto& [sensor, stream] : streams) list.push_back(std::move(stream));
  notes.push_back("axes and signs: phyphox writes Android's convention on both platforms");
  return assemble_recording("phyphox", std::move(list), {}, std::move(notes));
}

}  // namespace

std::optional<char> phyphox_delimiter(std::string_view header) {
  header = trim(header);
  const bool quoted = header.starts_with('"');
  const std::size_t end = quoted ? header.find('"', 1) : header.find(')');
  if (end == std::string_view::npos || end + 1 >= header.size()) return std::nullopt;
  const std::string first(lower(unquote(header.substr(0, end + 1))));
  if (!first.starts_with("time (") || !first.ends_with(")"))
    return std::nullopt;  // unit checked later
  const char delimiter = header[end + 1];
  if (delimiter != ',' && delimiter != ';' && delimiter != '\t') return std::nullopt;
  return delimiter;
}

Recording read_phyphox(const Source& source) {
  if (looks_like_zip(source.bytes)) return read_phyphox(ExportFiles(source));
  std::vector<std::string> notes;
  std::map<core::Sensor, SourcedStream> streams;
  std::optional<SourcedStream> linear;
  PhyphoxFile(source.name, notes).read(source.bytes, streams, linear);
  return phyphox_recording(std::move(streams), std::move(linear), std::move(notes), source.name);
}

Recording read_phyphox(const ExportFiles& files) {
  std::vector<std::string> notes;
  std::map<core::Sensor, SourcedStream> streams;
  std::optional<SourcedStream> linear;
  for (const std::string& file : files.files()) {
    if (iequals(file, "meta/device.csv")) {
      if (std::optional<std::string> note = device_note(files.read(file))) {
        notes.push_back(std::move(*note));
      }
    }
    if (file.starts_with("meta/") || !is_csv(file)) continue;
    const std::string content = files.read(file);
    PhyphoxFile(files.display_name(file), notes).read(content, streams, linear);
  }
  return phyphox_recording(std::move(streams), std::move(linear), std::move(notes), files.name());
}

}  // namespace pedonav::formats

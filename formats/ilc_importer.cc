#include "formats/ilc_importer.h"

#include <array>
#include <map>
#include <string_view>
#include <vector>

#include "formats/import_error.h"
#include "formats/line_reader.h"
#include "formats/record_fields.h"
#include "formats/sample_stream.h"
#include "formats/text_fields.h"

namespace pedonav::formats {
namespace {

constexpr std::int64_t kNsPerMs = 1'000'000;
constexpr std::int64_t kMaxMs = 9'000'000'000'000;  // keeps t_ns within int64

struct SensorType {
  std::string_view name;
  core::Sensor sensor;
  std::string_view units;
};

constexpr std::array<SensorType, 3> kSensorTypes = {{
    {"TYPE_ACCELEROMETER", core::Sensor::kAccelerometer, "m/s² with gravity (Android)"},
    {"TYPE_GYROSCOPE", core::Sensor::kGyroscope, "rad/s (Android)"},
    {"TYPE_MAGNETIC_FIELD", core::Sensor::kMagnetometer, "µT (Android)"},
}};

std::string_view header_value(std::string_view line, std::string_view key) {
  const std::size_t at = line.find(key);
  if (at == std::string_view::npos) return {};
  const std::string_view rest = line.substr(at + key.size());
  return trim(rest.substr(0, rest.find('\t')));
}

class IlcParser {
 public:
  explicit IlcParser(const std::string& file) : file_(file), fields_(file) {
    for (const SensorType& type : kSensorTypes)
      collectors_.emplace_back(file, std::string(type.name));
  }

  void parse(std::string_view line, std::size_t number) {
    line = trim(line);
    if (line.empty()) return;
    if (line.front() == '#') {
      remember_device(line);
      return;
    }
    const std::size_t tab = line.find('\t');
    const std::string_view type =
        tab == std::string_view::npos
            ? std::string_view{}
            : trim(line.substr(tab + 1, line.find('\t', tab + 1) - tab - 1));
    for (std::size_t i = 0; i < kSensorTypes.size(); ++i) {
      if (type == kSensorTypes[i].name) {
        parse_sensor(line, number, i);
        return;
      }
    }
    if (type == "TYPE_WAYPOINT") {
      parse_waypoint(line, number);
      return;
    }
    if (type.empty() || !type.starts_with("TYPE_")) {
      throw ImportError(file_, number,
                        "found " + quote_field(line) +
                            "; expected a record 'unix_ms<TAB>TYPE_...' or a '#' header line");
    }
    ++ignored_[std::string(type)];
  }

  Recording finish() {
    std::vector<SourcedStream> streams;
    for (std::size_t i = 0; i < kSensorTypes.size(); ++i) {
      streams.push_back({finish_stream(collectors_[i].rows(), kSensorTypes[i].sensor).samples,
                         file_, std::string(kSensorTypes[i].units)});
    }
    if (streams.front().samples.empty()) {
      throw ImportError(file_, 0,
                        "no TYPE_ACCELEROMETER records; expected an Indoor Location Competition "
                        "path file with accelerometer samples");
    }
    std::vector<std::string> notes;
    if (!device_.empty()) notes.push_back("device: " + device_);
    if (!ignored_.empty()) {
      std::string ignored = "records not used:";
      for (const auto& [type, count] : ignored_) {
        ignored += " " + type + " " + std::to_string(count) + ",";
      }
      ignored.pop_back();
      notes.push_back(ignored);
    }
    notes.push_back("reference positions: TYPE_WAYPOINT x, y in the site map's metric frame");
    return assemble_recording("ilc", std::move(streams), std::move(waypoints_), std::move(notes));
  }

 private:
  void remember_device(std::string_view line) {
    const std::string_view brand = header_value(line, "Brand:");
    if (brand.empty()) return;
    device_ = std::string(brand) + " " + std::string(header_value(line, "Model:"));
    const std::string_view android = header_value(line, "AndroidName:");
    if (!android.empty()) device_ += " (Android " + std::string(android) + ")";
  }

  std::int64_t parse_time(std::size_t number) const {
    std::int64_t t_ms = 0;
    const NumberStatus status = parse_int64(fields_[0], t_ms);
    if (status != NumberStatus::kOk || t_ms < -kMaxMs || t_ms > kMaxMs) {
      throw ImportError(file_, number,
                        "timestamp " + quote_field(fields_[0]) + " " +
                            std::string(describe(
                                status == NumberStatus::kOk ? NumberStatus::kOutOfRange : status)) +
                            "; expected Unix time in integer milliseconds");
    }
    return t_ms * kNsPerMs;
  }

  void parse_sensor(std::string_view line, std::size_t number, std::size_t type) {
    fields_.split(line, '\t');
    constexpr std::string_view kLayout = "unix_ms, TYPE, x, y, z";
    fields_.require(5, number, kLayout);
    const std::int64_t t_ns = parse_time(number);
    const Eigen::Vector3d value(fields_.number(2, number, kLayout),
                                fields_.number(3, number, kLayout),
                                fields_.number(4, number, kLayout));
    collectors_[type].add(t_ns, value, number);
  }

  void parse_waypoint(std::string_view line, std::size_t number) {
    fields_.split(line, '\t');
    constexpr std::string_view kLayout = "unix_ms, TYPE_WAYPOINT, x_m, y_m";
    fields_.require(4, number, kLayout);
    ReferencePosition waypoint;
    waypoint.t_ns = parse_time(number);
    waypoint.position_m = {fields_.number(2, number, kLayout), fields_.number(3, number, kLayout)};
    waypoints_.push_back(waypoint);
  }

  const std::string& file_;
  std::vector<RowCollector> collectors_;  // in kSensorTypes order
  std::vector<ReferencePosition> waypoints_;
  std::map<std::string, std::size_t> ignored_;
  std::string device_;
  RecordFields fields_;
};

}  // namespace

Recording read_ilc(const Source& source) {
  IlcParser parser(source.name);
  return read_records(source, parser);
}

}  // namespace pedonav::formats

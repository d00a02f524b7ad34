#include "formats/ipin_importer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <string_view>
#include <vector>

#include "formats/import_error.h"
#include "formats/line_reader.h"
#include "formats/local_frame.h"
#include "formats/record_fields.h"
#include "formats/sample_stream.h"
#include "formats/text_fields.h"

namespace pedonav::formats {
namespace {

// Sensors whose clocks agree this well (median app − sensor offsets) share one clock.
constexpr std::int64_t kSharedClockToleranceNs = 50'000'000;

struct SensorRecord {
  std::string_view tag;
  core::Sensor sensor;
  std::string_view units;
};

constexpr std::array<SensorRecord, 3> kSensorRecords = {{
    {"ACCE", core::Sensor::kAccelerometer, "m/s² with gravity (Android)"},
    {"GYRO", core::Sensor::kGyroscope, "rad/s (Android)"},
    {"MAGN", core::Sensor::kMagnetometer, "µT (Android)"},
}};

// One inertial record: both timestamps, so that the clock can be chosen once all are read.
struct DualRow {
  std::int64_t app_ns = 0;
  std::int64_t sensor_ns = 0;
  Eigen::Vector3d value = Eigen::Vector3d::Zero();
  std::size_t line = 0;
};

struct Landmark {
  std::int64_t t_ns = 0;
  double latitude_deg = 0.0;
  double longitude_deg = 0.0;
};

std::int64_t median(std::vector<std::int64_t> values) {
  const auto middle = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

class IpinParser {
 public:
  explicit IpinParser(const std::string& file) : file_(file), fields_(file) {}

  void parse(std::string_view line, std::size_t number) {
    line = trim(line);
    if (line.empty()) return;
    if (line.front() == '%') {
      remember_device(line);
      return;
    }
    const std::size_t semicolon = line.find(';');
    if (semicolon != 4 || !std::all_of(line.begin(), line.begin() + 4, [](char c) {
          return (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
        })) {
      throw ImportError(file_, number,
                        "found " + quote_field(line) +
                            "; expected a record 'TAG;app_s;...' (ACCE, GYRO, POSI, ...) or a "
                            "'%' comment line");
    }
    const std::string_view tag = line.substr(0, semicolon);
    for (std::size_t i = 0; i < kSensorRecords.size(); ++i) {
      if (tag == kSensorRecords[i].tag) {
        parse_sensor(line, number, i);
        return;
      }
    }
    if (tag == "POSI") {
      parse_landmark(line, number);
      return;
    }
    ++ignored_[std::string(tag)];
  }

  Recording finish() {
    if (rows_[0].empty()) {
      throw ImportError(file_, 0,
                        "no ACCE records; expected a GetSensorData log with accelerometer samples");
    }
    std::vector<std::string> notes;
    if (!device_.empty()) notes.push_back("device: " + device_);
    std::array<std::int64_t, kSensorRecords.size()> offsets_ns{};
    const bool use_sensor_clock = choose_clock(offsets_ns, notes);
    std::vector<SourcedStream> streams;
    for (std::size_t i = 0; i < kSensorRecords.size(); ++i) {
      std::vector<TimedRow> timed;
      timed.reserve(rows_[i].size());
      for (const DualRow& row : rows_[i]) {
        timed.push_back(
            {use_sensor_clock ? row.sensor_ns + offsets_ns[i] : row.app_ns, row.value, row.line});
      }
      streams.push_back({finish_stream(timed, kSensorRecords[i].sensor).samples, file_,
                         std::string(kSensorRecords[i].units)});
    }
    if (!ignored_.empty()) {
      std::string ignored = "records not used:";
      for (const auto& [tag, count] : ignored_)
        ignored += " " + tag + " " + std::to_string(count) + ",";
      ignored.pop_back();
      notes.push_back(ignored);
    }
    std::vector<ReferencePosition> reference;
    if (!landmarks_.empty()) {
      std::stable_sort(landmarks_.begin(), landmarks_.end(),
                       [](const Landmark& a, const Landmark& b) { return a.t_ns < b.t_ns; });
      const LocalTangentFrame frame(landmarks_.front().latitude_deg,
                                    landmarks_.front().longitude_deg);
      for (const Landmark& landmark : landmarks_) {
        reference.push_back({landmark.t_ns,
                             frame.east_north_m(landmark.latitude_deg, landmark.longitude_deg),
                             landmark.latitude_deg, landmark.longitude_deg});
      }
      notes.push_back(
          "reference positions: POSI latitude/longitude as east/north metres around the first "
          "landmark");
    }
    return assemble_recording("ipin", std::move(streams), std::move(reference), std::move(notes));
  }

 private:
  // Sensor clock moved onto the app clock unless some sensor's sensor_s goes back in time.
  bool choose_clock(std::array<std::int64_t, kSensorRecords.size()>& offsets_ns,
                    std::vector<std::string>& notes) const {
    for (std::size_t i = 0; i < kSensorRecords.size(); ++i) {
      const std::vector<DualRow>& rows = rows_[i];
      for (std::size_t k = 1; k < rows.size(); ++k) {
        if (rows[k].sensor_ns < rows[k - 1].sensor_ns) {
          notes.push_back("clock: app timestamps for all sensors, because the " +
                          std::string(kSensorRecords[i].tag) +
                          " sensor timestamp goes back on line " + std::to_string(rows[k].line));
          return false;
        }
      }
    }
    std::vector<std::int64_t> all_offsets_ns;
    std::int64_t low_ns = 0;
    std::int64_t high_ns = 0;
    bool any = false;
    for (std::size_t i = 0; i < kSensorRecords.size(); ++i) {
      if (rows_[i].empty()) continue;
      std::vector<std::int64_t> sensor_offsets_ns;
      sensor_offsets_ns.reserve(rows_[i].size());
      for (const DualRow& row : rows_[i]) sensor_offsets_ns.push_back(row.app_ns - row.sensor_ns);
      all_offsets_ns.insert(all_offsets_ns.end(), sensor_offsets_ns.begin(),
                            sensor_offsets_ns.end());
      offsets_ns[i] = median(std::move(sensor_offsets_ns));
      low_ns = any ? std::min(low_ns, offsets_ns[i]) : offsets_ns[i];
      high_ns = any ? std::max(high_ns, offsets_ns[i]) : offsets_ns[i];
      any = true;
    }
    if (high_ns - low_ns <= kSharedClockToleranceNs) {
      const std::int64_t shared_ns = median(std::move(all_offsets_ns));
      offsets_ns.fill(shared_ns);
      notes.push_back(
          "clock: sensor timestamps (exact sampling intervals) moved onto the app clock "
          "shared with POSI by the median app − sensor offset, " +
          format_seconds(shared_ns) + " s");
    } else {
      notes.push_back(
          "clock: each sensor's timestamps moved onto the app clock by its own median "
          "offset; the sensor clocks differ by up to " +
          format_number("%.1f ms", static_cast<double>(high_ns - low_ns) / 1e6));
    }
    return true;
  }

  void remember_device(std::string_view line) {
    for (const std::string_view key : {"Manufacturer:", "Model:"}) {
      const std::size_t at = line.find(key);
      if (at == std::string_view::npos) continue;
      if (!device_.empty()) device_ += ' ';
      device_ += std::string(trim(line.substr(at + key.size())));
    }
  }

  std::int64_t parse_time(std::size_t index, std::size_t number, std::string_view layout) const {
    std::int64_t t_ns = 0;
    const NumberStatus status = parse_seconds_ns(fields_[index], t_ns);
    if (status != NumberStatus::kOk) fields_.fail(index, status, number, layout);
    return t_ns;
  }

  void parse_sensor(std::string_view line, std::size_t number, std::size_t type) {
    fields_.split(line, ';');
    const std::string layout =
        std::string(kSensorRecords[type].tag) + ";app_s;sensor_s;x;y;z;accuracy";
    fields_.require(6, number, layout);
    DualRow row;
    row.app_ns = parse_time(1, number, layout);
    row.sensor_ns = parse_time(2, number, layout);
    row.value = {fields_.number(3, number, layout), fields_.number(4, number, layout),
                 fields_.number(5, number, layout)};
    row.line = number;
    std::vector<DualRow>& rows = rows_[type];
    if (!rows.empty() && row.app_ns < rows.back().app_ns) {
      throw ImportError(
          file_, number,
          std::string(kSensorRecords[type].tag) + " app timestamp " + std::string(fields_[1]) +
              " s is earlier than " + format_seconds(rows.back().app_ns) + " s on line " +
              std::to_string(rows.back().line) + "; expected each sensor's records in time order");
    }
    rows.push_back(row);
  }

  void parse_landmark(std::string_view line, std::size_t number) {
    fields_.split(line, ';');
    constexpr std::string_view kLayout = "POSI;app_s;counter;latitude;longitude;floor;building";
    fields_.require(5, number, kLayout);
    Landmark landmark;
    landmark.t_ns = parse_time(1, number, kLayout);
    landmark.latitude_deg = fields_.number(3, number, kLayout);
    landmark.longitude_deg = fields_.number(4, number, kLayout);
    if (std::abs(landmark.latitude_deg) > 90.0 || std::abs(landmark.longitude_deg) > 180.0) {
      throw ImportError(file_, number,
                        "latitude " + std::string(fields_[3]) + ", longitude " +
                            std::string(fields_[4]) +
                            " is not a position; expected degrees within ±90 and ±180");
    }
    landmarks_.push_back(landmark);
  }

  const std::string& file_;
  std::array<std::vector<DualRow>, kSensorRecords.size()> rows_;
  std::vector<Landmark> landmarks_;
  std::map<std::string, std::size_t> ignored_;
  std::string device_;
  RecordFields fields_;
};

}  // namespace

Recording read_ipin(const Source& source) {
  IpinParser parser(source.name);
  return read_records(source, parser);
}

}  // namespace pedonav::formats

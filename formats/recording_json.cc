#include "formats/recording_json.h"

namespace pedonav::formats {

nlohmann::json import_report_to_json(const ImportReport& report) {
  nlohmann::json streams = nlohmann::json::array();
  for (const StreamReport& stream : report.streams) {
    streams.push_back({{"sensor", core::sensor_name(stream.sensor)},
                       {"source", stream.source},
                       {"samples", stream.samples},
                       {"median_rate_hz", stream.median_rate_hz},
                       {"first_t_ns", stream.first_t_ns},
                       {"last_t_ns", stream.last_t_ns},
                       {"units", stream.units}});
  }
  return {{"format", report.format},
          {"streams", streams},
          {"reference_positions", report.reference_positions},
          {"first_t_ns", report.first_t_ns},
          {"last_t_ns", report.last_t_ns},
          {"duration_s", core::ns_to_s(report.last_t_ns - report.first_t_ns)},
          {"notes", report.notes}};
}

}  // namespace pedonav::formats

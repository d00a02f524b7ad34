#pragma once

#include <nlohmann/json.hpp>

#include "formats/recording.h"

namespace pedonav::formats {

// Wire form of an import report, shared by `pedonav process --json` and `pedonav eval`:
// {format, streams: [{sensor, source, samples, median_rate_hz, first_t_ns, last_t_ns, units}],
// reference_positions, first_t_ns, last_t_ns, duration_s, notes: [...]}.
nlohmann::json import_report_to_json(const ImportReport& report);

}  // namespace pedonav::formats

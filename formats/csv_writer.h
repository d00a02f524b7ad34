#pragma once

#include <ostream>
#include <span>
#include <string>
#include <vector>

#include "core/sample.h"
#include "core/step_positioner.h"

namespace pedonav::formats {

// Writes samples in the two-file CSV format (one file per sensor): a `t,x,y,z` header, then one
// line per sample with t in seconds and exactly 9 decimals (formatted from the integer t_ns, so
// epoch timestamps survive exactly) and values with 10 significant digits (relative error below
// 1e-9). read_csv of the output, with time unit s or detected, gives back the same t_ns.
// The sensor is not written: it is implied by the file. Write failures are left in out's state.
void write_csv_stream(std::ostream& out, const std::vector<core::Sample>& samples);

// The same in pieces, for a file written as samples arrive: the header once, then rows.
void write_csv_header(std::ostream& out);
void write_csv_rows(std::ostream& out, std::span<const core::Sample> samples);

// The step track as CSV, the same from `process --trajectory` and GET .../trajectory?format=csv:
// `index,t_s,x_m,y_m,heading_rad,length_m`, one row per step with the position after it, t in
// seconds with exactly 9 decimals (from the integer t_ns, so nothing is lost), metres to 0.1 mm.
std::string trajectory_csv(const std::vector<core::Step>& steps);

}  // namespace pedonav::formats
